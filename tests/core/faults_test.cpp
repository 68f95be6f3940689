// Issue 20 in core: strict JSON values, duplicate keys, temporary names, the memory helper, the
// output-folder lock.
#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <functional>

#include "lisar/core/atomic_file.hpp"
#include "lisar/core/error.hpp"
#include "lisar/core/json_options.hpp"
#include "lisar/core/memory.hpp"
#include "lisar/core/output_lock.hpp"
#include "test_support.hpp"

namespace lisar {
namespace {

using nlohmann::json;

std::string errorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(StrictJson, NoSilentWrapOrTruncation) {
  const json j = json::parse(R"({"count": -1, "half": 2.5, "big": 5000000000, "flag": 1,
                                 "name": 3, "ok": 7, "real": 7})");
  std::size_t count = 0;
  int half = 0, big = 0;
  bool flag = false;
  std::string name;
  EXPECT_EQ(errorOf([&] { readOptional(j, "count", count, "f"); }),
            "f: key 'count': must be >= 0 (got -1)");
  EXPECT_EQ(errorOf([&] { readOptional(j, "half", half, "f"); }),
            "f: key 'half': expected an integer (got 2.5)");
  EXPECT_EQ(errorOf([&] { readOptional(j, "big", big, "f"); }),
            "f: key 'big': must be <= 2147483647 (got 5000000000)");
  EXPECT_EQ(errorOf([&] { readOptional(j, "flag", flag, "f"); }),
            "f: key 'flag': wrong type (number)");
  EXPECT_EQ(errorOf([&] { readOptional(j, "name", name, "f"); }),
            "f: key 'name': wrong type (number)");
  std::uint8_t small = 0;
  double real = 0;
  EXPECT_TRUE(readOptional(j, "ok", small, "f"));
  EXPECT_EQ(small, 7);
  EXPECT_TRUE(readOptional(j, "real", real, "f"));  // an integer is a number
  EXPECT_EQ(real, 7.0);
}

TEST(StrictJson, DuplicateKeysAndOverflowAreErrorsNamingThePath) {
  EXPECT_EQ(errorOf([] { parseJsonStrict(R"({"a": {"b": 1, "b": 2}})", "s.json"); }),
            "s.json: duplicate key 'a.b' (each key once per object)");
  EXPECT_EQ(errorOf([] { parseJsonStrict(R"({"a": [{"x": 1}, {"x": 2, "x": 3}]})", "s.json"); }),
            "s.json: duplicate key 'a.x' (each key once per object)");
  // The same key in sibling objects is no duplicate.
  EXPECT_EQ(parseJsonStrict(R"({"a": {"x": 1}, "b": {"x": 2}})", "s.json")["b"]["x"], 2);
  const std::string overflow = errorOf([] { parseJsonStrict(R"({"r": 1e309})", "s.json"); });
  EXPECT_EQ(overflow.rfind("s.json: invalid JSON: number overflow parsing '1e309'", 0), 0u)
      << overflow;
  const std::string syntax = errorOf([] { parseJsonStrict(R"({"r": })", "s.json"); });
  EXPECT_EQ(syntax.rfind("s.json: invalid JSON at byte 7: ", 0), 0u) << syntax;
  EXPECT_EQ(syntax.find("json.exception"), std::string::npos) << syntax;
}

TEST(AtomicOutput, TemporaryNamesCarryThePidAndAreUnique) {
  test::TempDir dir;
  AtomicOutput a(dir / "image.exr"), b(dir / "image.exr");
  EXPECT_NE(a.tempPath(), b.tempPath());
  EXPECT_EQ(a.tempPath().extension(), ".exr");  // GDAL and OpenEXR pick the format from it
  EXPECT_EQ(temporaryOwnerPid(a.tempPath().filename().string()), ::getpid());
  EXPECT_EQ(temporaryOwnerPid(".cloud.tmp123_7.las"), 123);
  EXPECT_EQ(temporaryOwnerPid(".cloud.tmp123_7"), 123);
  for (const char* other : {"cloud.tmp123_7.las", ".cloud.tmp_7.las", ".cloud.tmp123.las",
                            ".cloud.tmp123_x.las", "mosaic.tmp.tif"})
    EXPECT_EQ(temporaryOwnerPid(other), -1) << other;
}

TEST(AtomicOutput, AnEmptyTemporaryIsNeverCommittedAndThePreviousFileStays) {
  test::TempDir dir;
  writeFileAtomic(dir / "a.json", "{}");
  {
    AtomicOutput out(dir / "a.json");
    std::ofstream(out.tempPath()).flush();  // a writer that "succeeded" without writing
    EXPECT_EQ(errorOf([&] { out.commit(); }),
              (dir / "a.json").string() + ": cannot write: nothing was written (disk full?)");
  }
  std::ifstream in(dir / "a.json");
  std::string text;
  in >> text;
  EXPECT_EQ(text, "{}");
  EXPECT_EQ(std::distance(std::filesystem::directory_iterator(dir.path()),
                          std::filesystem::directory_iterator()),
            1);  // the temporary is gone
}

TEST(AtomicOutput, StaleTemporariesOfDeadProcessesOnly) {
  test::TempDir dir;
  long dead = 4000000;
  while (dead > 1000 && !(::kill(pid_t(dead), 0) != 0 && errno == ESRCH)) dead -= 7919;
  std::filesystem::create_directories(dir / "sub");
  const auto stale = dir / "sub" / concat(".dtm.tmp", dead, "_3.tif");
  const auto mine = dir / concat(".dtm.tmp", ::getpid(), "_3.tif");
  const auto init = dir / ".dtm.tmp1_3.tif";  // pid 1 is alive
  for (const auto& p : {stale, mine, init}) std::ofstream(p) << "12345";
  const StaleTemporaries removed = removeStaleTemporaries(dir.path());
  EXPECT_EQ(removed.files, 1u);
  EXPECT_EQ(removed.bytes, 5u);
  EXPECT_FALSE(std::filesystem::exists(stale));
  EXPECT_TRUE(std::filesystem::exists(mine));
  EXPECT_TRUE(std::filesystem::exists(init));
}

TEST(Memory, EnvironmentLimitAndMessage) {
  ::setenv("LISAR_MEMORY_LIMIT", "600M", 1);
  EXPECT_EQ(availableMemoryBytes(), 600ull * 1024 * 1024);
  EXPECT_EQ(errorOf([] { requireMemory(2e9, "dtm: a raster", "use a coarser --resolution"); }),
            "dtm: a raster needs about 2 GB of memory, 629 MB is available; use a coarser "
            "--resolution");
  EXPECT_NO_THROW(requireMemory(1e8, "x", "y"));
  EXPECT_THROW(requireMemory(NAN, "x", "y"), Error);
  ::unsetenv("LISAR_MEMORY_LIMIT");
  EXPECT_GT(availableMemoryBytes(), 0u);
  EXPECT_EQ(formatBytes(999), "999 bytes");
  EXPECT_EQ(formatBytes(1.5e9), "1.5 GB");
}

TEST(OutputLock, ASecondHolderFailsAtOnceNamingThePid) {
  test::TempDir dir;
  {
    const OutputLock first(dir / "out");
    EXPECT_EQ(errorOf([&] { OutputLock second(dir / "out"); }),
              concat((dir / "out").string(), ": another lisar (pid ", ::getpid(),
                     ") is writing this output folder; wait for it to finish or use another "
                     "output folder"));
  }
  EXPECT_NO_THROW(OutputLock again(dir / "out"));  // released with its holder
}

}  // namespace
}  // namespace lisar
