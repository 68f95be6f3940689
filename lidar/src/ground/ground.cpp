// Ground method dispatch, candidates, class writing and the Sithole-Vosselman error measures.
#include "lisar/lidar/ground.hpp"

#include <algorithm>

#include "lisar/core/error.hpp"
#include "lisar/lidar/extent.hpp"

namespace lisar {

GroundMethod groundMethodFromString(const std::string& name) {
  if (name == "auto") return GroundMethod::Auto;
  if (name == "class") return GroundMethod::Class;
  if (name == "smrf") return GroundMethod::Smrf;
  if (name == "pmf") return GroundMethod::Pmf;
  throw Error(concat("ground: unknown method '", name, "' (expected auto, class, smrf or pmf)"));
}

std::string toString(GroundMethod method) {
  switch (method) {
    case GroundMethod::Auto: return "auto";
    case GroundMethod::Class: return "class";
    case GroundMethod::Smrf: return "smrf";
    case GroundMethod::Pmf: return "pmf";
  }
  return "?";
}

std::vector<std::uint8_t> groundCandidates(const PointCloud& cloud, bool allReturns) {
  const std::size_t n = cloud.size();
  std::vector<std::uint8_t> mask(n, 1);
  const bool returns = !allReturns && cloud.hasReturns();
  const bool classes = cloud.hasClassification();
  for (std::size_t i = 0; i < n; ++i) {
    // A malformed return number 0 is kept as a candidate rather than silently dropped.
    if (returns && cloud.returnNumber[i] != 0 && cloud.returnNumber[i] < cloud.numberOfReturns[i])
      mask[i] = 0;
    if (classes && (cloud.classification[i] == 7 || cloud.classification[i] == 18)) mask[i] = 0;
  }
  return mask;
}

GroundResult classifyGround(const PointCloud& cloud, const GroundOptions& options) {
  if (cloud.empty()) throw Error("ground: the cloud has no points");
  GroundResult result;
  std::vector<std::uint8_t> candidates = groundCandidates(cloud, options.allReturns);
  // Far outliers are no ground: they would stretch the filter's raster (extent.hpp).
  const RobustExtent extent = robustXyExtent(cloud);
  for (std::size_t i = 0; i < cloud.size(); ++i)
    if (candidates[i] && !extent.accepts(cloud.x[i], cloud.y[i])) candidates[i] = 0;
  result.candidates = std::size_t(std::count(candidates.begin(), candidates.end(), 1));
  std::size_t classGround = 0;
  if (cloud.hasClassification())
    classGround = std::size_t(std::count(cloud.classification.begin(), cloud.classification.end(),
                                         std::uint8_t(2)));
  GroundMethod method = options.method;
  if (method == GroundMethod::Auto) {
    const bool enough = classGround >= options.minClassPoints &&
                        double(classGround) >= options.minClassFraction * double(cloud.size());
    method = enough ? GroundMethod::Class : GroundMethod::Smrf;
  }
  result.methodUsed = method;
  if (method == GroundMethod::Class) {
    if (classGround == 0)
      throw Error("ground: --method class: the cloud has no class-2 (ground) points; use smrf");
    result.isGround.resize(cloud.size());
    for (std::size_t i = 0; i < cloud.size(); ++i)
      result.isGround[i] = cloud.classification[i] == 2;
  } else {
    if (result.candidates == 0)
      throw Error(
          "ground: no ground candidates (no last or only returns outside the noise classes 7 "
          "and 18); try --all-returns");
    result.isGround = method == GroundMethod::Smrf ? smrfGround(cloud, candidates, options.smrf)
                                                   : pmfGround(cloud, candidates, options.pmf);
  }
  result.groundCount = std::size_t(std::count(result.isGround.begin(), result.isGround.end(), 1));
  return result;
}

void applyGroundClasses(PointCloud& cloud, const std::vector<std::uint8_t>& isGround) {
  LISAR_CHECK(isGround.size() == cloud.size());
  if (cloud.classification.size() != cloud.size()) cloud.classification.assign(cloud.size(), 0);
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    std::uint8_t& c = cloud.classification[i];
    if (isGround[i])
      c = 2;
    else if (c == 0 || c == 2)
      c = 1;
  }
}

GroundErrors compareGround(const std::vector<std::uint8_t>& reference,
                           const std::vector<std::uint8_t>& predicted,
                           const std::vector<std::uint8_t>& considered) {
  LISAR_CHECK(reference.size() == predicted.size());
  LISAR_CHECK(considered.empty() || considered.size() == reference.size());
  GroundErrors e;
  for (std::size_t i = 0; i < reference.size(); ++i) {
    if (!considered.empty() && !considered[i]) continue;
    if (reference[i]) {
      ++e.referenceGround;
      e.groundRejected += !predicted[i];
    } else {
      ++e.referenceObject;
      e.objectAccepted += predicted[i] != 0;
    }
  }
  return e;
}

}  // namespace lisar
