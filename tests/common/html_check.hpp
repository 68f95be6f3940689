#pragma once
// Checks of the report pages shared by the report and end-to-end suites: well-formedness as XML
// (the pages are written that way: every element closed, attributes quoted, & as entities) and
// the files a page references.
#include <cctype>
#include <string>
#include <vector>

namespace lisar::test {

// "" when html is well-formed, else what is wrong and at which byte.
inline std::string checkWellFormed(const std::string& html) {
  std::vector<std::string> open;
  std::size_t i = 0;
  const std::size_t n = html.size();
  auto fail = [&](const std::string& what) { return what + " at byte " + std::to_string(i); };
  auto entityAt = [&](std::size_t p) {
    std::size_t q = p + 1;
    while (q < n && (std::isalnum(static_cast<unsigned char>(html[q])) || html[q] == '#')) ++q;
    return q > p + 1 && q < n && html[q] == ';';
  };
  if (html.compare(0, 15, "<!DOCTYPE html>") == 0) i = 15;
  while (i < n) {
    if (html[i] == '&') {
      if (!entityAt(i)) return fail("bare &");
      ++i;
      continue;
    }
    if (html[i] != '<') {
      if (html[i] == '>') return fail("bare >");
      ++i;
      continue;
    }
    if (html.compare(i, 4, "<!--") == 0) {
      const auto end = html.find("-->", i);
      if (end == std::string::npos) return fail("unclosed comment");
      i = end + 3;
      continue;
    }
    const bool closing = i + 1 < n && html[i + 1] == '/';
    std::size_t p = i + (closing ? 2 : 1);
    std::size_t q = p;
    while (q < n &&
           (std::isalnum(static_cast<unsigned char>(html[q])) || html[q] == '-' || html[q] == ':'))
      ++q;
    const std::string name = html.substr(p, q - p);
    if (name.empty()) return fail("tag without a name");
    if (closing) {
      if (q >= n || html[q] != '>') return fail("malformed closing tag </" + name);
      if (open.empty() || open.back() != name)
        return fail("</" + name + "> closes <" + (open.empty() ? "nothing" : open.back()) + ">");
      open.pop_back();
      i = q + 1;
      continue;
    }
    // Attributes: name="value" (no < in values, & only as entities).
    bool selfClosing = false;
    for (;;) {
      while (q < n && std::isspace(static_cast<unsigned char>(html[q]))) ++q;
      if (q >= n) return fail("unclosed tag <" + name);
      if (html[q] == '>') break;
      if (html[q] == '/' && q + 1 < n && html[q + 1] == '>') {
        selfClosing = true;
        ++q;
        break;
      }
      std::size_t a = q;
      while (q < n && (std::isalnum(static_cast<unsigned char>(html[q])) || html[q] == '-' ||
                       html[q] == ':' || html[q] == '_'))
        ++q;
      if (q == a || q >= n || html[q] != '=' || q + 1 >= n || html[q + 1] != '"')
        return fail("attribute of <" + name + "> not name=\"value\"");
      q += 2;
      while (q < n && html[q] != '"') {
        if (html[q] == '<') return fail("< in an attribute of <" + name + ">");
        if (html[q] == '&' && !entityAt(q)) return fail("bare & in an attribute of <" + name + ">");
        ++q;
      }
      if (q >= n) return fail("unclosed attribute of <" + name + ">");
      ++q;
    }
    i = q + 1;
    if (selfClosing) continue;
    if (name == "style" || name == "script") {  // raw text up to the closing tag
      const auto end = html.find("</" + name + ">", i);
      if (end == std::string::npos) return fail("unclosed <" + name + ">");
      i = end + name.size() + 3;
      continue;
    }
    open.push_back(name);
  }
  if (!open.empty()) return "unclosed <" + open.back() + "> at the end";
  return "";
}

// The values of every href="..." and src="..." that name a file (no #fragment, no scheme),
// percent-decoded.
inline std::vector<std::string> referencedFiles(const std::string& html) {
  std::vector<std::string> files;
  for (const std::string attr : {" href=\"", " src=\""}) {
    for (std::size_t p = html.find(attr); p != std::string::npos; p = html.find(attr, p + 1)) {
      const std::size_t start = p + attr.size(), end = html.find('"', start);
      const std::string value = html.substr(start, end - start);
      if (value.empty() || value[0] == '#' || value.find(':') != std::string::npos) continue;
      std::string decoded;
      for (std::size_t k = 0; k < value.size(); ++k) {
        if (value[k] == '%' && k + 2 < value.size()) {
          decoded += char(std::stoi(value.substr(k + 1, 2), nullptr, 16));
          k += 2;
        } else {
          decoded += value[k];
        }
      }
      files.push_back(decoded);
    }
  }
  return files;
}

}  // namespace lisar::test
