// The simulated airborne scanner: parallel flight lines, a rotating-mirror scan across track,
// one ray per pulse, multiple returns through porous crowns, range noise, GPS time.
#include <algorithm>
#include <atomic>
#include <cmath>
#include <thread>

#include "lisar/core/error.hpp"
#include "lisar/core/progress.hpp"
#include "synth_internal.hpp"

namespace lisar {

namespace {

using synth::CrownSpan;
using synth::SceneData;
using synth::SolidHit;

constexpr double kGpsStart = 3.0e8;   // adjusted standard GPS seconds (2019-07)
constexpr double kTurnTime = 90.0;    // seconds between flight lines
constexpr double kEventShare = 0.25;  // energy share returned by one partial hit in a crown
constexpr double kStopChance = 0.12;  // chance that a partial hit blocks the rest of the beam
constexpr int kScanLinesPerChunk = 48;

struct ScanPlan {
  int lines = 0;
  std::vector<double> lineX;
  double swath = 0, spacing = 0, lineDensity = 0, sampling = 0;
  int across = 0, scanLines = 0;
  double scanPeriod = 0, pulsePeriod = 0, lineDuration = 0, sensorZ = 0, halfAngle = 0;
};

ScanPlan planScan(const SceneData& s) {
  const SynthOptions& o = s.options;
  ScanPlan p;
  const double L = o.extent;
  p.halfAngle = o.scanHalfAngleDeg * M_PI / 180.0;
  p.swath = 2 * o.altitude * std::tan(p.halfAngle);
  p.spacing = p.swath * (1 - o.overlap);
  p.lines = L <= p.swath ? 1 : 1 + int(std::ceil((L - p.swath) / p.spacing - 1e-9));
  if (p.lines == 1 && o.overlap > 0 && L > 0.5 * p.swath) p.lines = 2;  // always show overlap
  double covered = 0;
  for (int k = 0; k < p.lines; ++k) {
    const double x = L / 2 + (k - (p.lines - 1) / 2.0) * p.spacing;
    p.lineX.push_back(x);
    covered += std::max(0.0, std::min(L, x + p.swath / 2) - std::max(0.0, x - p.swath / 2));
  }
  // Pulses per m^2 of one swath so that the scene receives `density` pulses per m^2 on average.
  p.lineDensity = o.density * L / covered;
  p.sampling = 1.0 / std::sqrt(p.lineDensity);
  p.across = std::max(2, int(std::lround(p.swath / p.sampling)));
  p.scanLines = int(std::ceil(L / p.sampling));
  p.scanPeriod = p.sampling / o.speed;
  p.pulsePeriod = p.scanPeriod / p.across;
  p.lineDuration = p.scanLines * p.scanPeriod;
  p.sensorZ = o.baseElevation + o.altitude;
  return p;
}

struct Return {
  double t;
  int kind;  // SolidHit::Kind, or -1 for a crown
  int index;
  double energy;
};

struct ChunkResult {
  PointCloud cloud;
  std::uint64_t pulses = 0, multi = 0;
};

int vegetationClass(double heightAboveGround) {
  return heightAboveGround < 2.0 ? 3 : heightAboveGround < 5.0 ? 4 : 5;
}

void initChunk(PointCloud& c, const Crs& crs) {
  c.crs = crs;
  c.sourceFormat = "synthetic";
  c.extra.push_back({"region_id", "true region id (regions.csv)", 6, {}, std::nullopt});
}

void pushPoint(PointCloud& c, double x, double y, double z, std::uint16_t intensity, int rn, int nr,
               int cls, double gps, float angle, int material, int line, int region) {
  c.x.push_back(x);
  c.y.push_back(y);
  c.z.push_back(z);
  c.intensity.push_back(intensity);
  c.returnNumber.push_back(std::uint8_t(rn));
  c.numberOfReturns.push_back(std::uint8_t(nr));
  c.classification.push_back(std::uint8_t(cls));
  c.gpsTime.push_back(gps);
  c.scanAngleDeg.push_back(angle);
  c.userData.push_back(std::uint8_t(material));
  c.pointSourceId.push_back(std::uint16_t(line));
  c.extra[0].values.push_back(region);
}

class Scanner {
 public:
  Scanner(const SceneData& s, const ScanPlan& plan) : s_(s), p_(plan) {}

  void scanChunk(int line, int j0, int j1, ChunkResult& out) {
    const SynthOptions& o = s_.options;
    const double L = o.extent;
    const bool north = line % 2 == 0;  // even lines fly north, odd ones south
    const double side = north ? 1.0 : -1.0;
    const double lineT0 = kGpsStart + line * (p_.lineDuration + kTurnTime);
    const double dAlpha = 2 * p_.halfAngle / p_.across;
    for (int j = j0; j < j1; ++j)
      for (int i = 0; i < p_.across; ++i) {
        const double alpha = -p_.halfAngle + (i + 0.5) * dAlpha;  // positive: right of track
        const double along = (j + (i + 0.5) / p_.across) * p_.sampling;
        const double sy = north ? along : p_.scanLines * p_.sampling - along;
        const double sx = p_.lineX[line];
        const double footX = sx + side * o.altitude * std::tan(alpha);
        if (footX < 0 || footX >= L || sy < 0 || sy >= L) continue;
        ++out.pulses;
        const std::uint64_t pulseId = std::uint64_t(j) * p_.across + i;
        synth::Rng rng(synth::hashKey(o.seed, 0x5ca7ULL, std::uint64_t(line), pulseId));
        const std::array<double, 3> origin{sx, sy, p_.sensorZ};
        const std::array<double, 3> dir{side * std::sin(alpha), 0.0, -std::cos(alpha)};
        const double gps = lineT0 + double(pulseId) * p_.pulsePeriod;
        tracePulse(origin, dir, rng, gps, float(alpha * 180.0 / M_PI), line, out);
      }
  }

 private:
  void tracePulse(const std::array<double, 3>& o, const std::array<double, 3>& d, synth::Rng& rng,
                  double gps, float angleDeg, int line, ChunkResult& out) {
    const SynthOptions& opt = s_.options;
    SolidHit hit;
    synth::castRay(s_, o, d, hit, spans_);
    // Partial hits inside crowns: a Poisson process along each crown chord.
    events_.clear();
    for (const CrownSpan& sp : spans_) {
      const double rate = s_.crowns[sp.crown].extinction;
      for (double t = sp.t0 + rng.exponential(rate); t < sp.t1; t += rng.exponential(rate))
        events_.push_back({t, -1, sp.crown, 0});
    }
    std::sort(events_.begin(), events_.end(),
              [](const Return& a, const Return& b) { return a.t < b.t; });
    returns_.clear();
    double energy = 1.0, lastT = -1e30;
    bool blocked = false;
    for (const Return& e : events_) {
      if (int(returns_.size()) == opt.maxReturns) break;
      if (e.t - lastT < opt.minReturnSeparation) continue;  // inside the detector's dead zone
      returns_.push_back({e.t, -1, e.index, energy * kEventShare});
      energy *= 1 - kEventShare;
      lastT = e.t;
      if (rng.uniform() < kStopChance) {
        blocked = true;
        break;
      }
    }
    if (!blocked && int(returns_.size()) < opt.maxReturns &&
        hit.t - lastT >= opt.minReturnSeparation) {
      const bool dropped = hit.kind == SolidHit::Water && rng.uniform() < opt.waterDropout;
      if (!dropped) returns_.push_back({hit.t, int(hit.kind), hit.index, energy});
    }
    // Positions first (noise draws in a fixed order), then the points inside the scene.
    const double L = opt.extent;
    const int n = int(returns_.size());
    int kept = 0;
    struct Point {
      double x, y, z;
      int cls, material, region;
      double intensity;
    };
    Point pts[16];
    for (int r = 0; r < n; ++r) {
      const Return& ret = returns_[r];
      const double noise = opt.rangeNoise * rng.normal();
      const double t = ret.t;
      double dz = 0;
      const double hx = o[0] + t * d[0], hy = o[1] + t * d[1];
      Point p{};
      double cosInc = 0.8, reflectance = 0;
      if (ret.kind < 0) {
        p.material = int(SynthMaterial::Foliage);
        p.region = s_.crowns[ret.index].region;
      } else {
        double sigma = 0, offset = 0;
        if (ret.kind == SolidHit::Terrain) {
          p.region = s_.regionAt(hx, hy);
          const SynthRegion& reg = s_.regions[p.region - 1];
          p.material = int(reg.floorMaterial);
          p.cls = reg.floorClass;
          sigma = reg.floorRoughness;
          offset = reg.material == reg.floorMaterial ? reg.meanOffset : 0.0;
        } else if (ret.kind == SolidHit::Water) {
          p.region = s_.ponds[ret.index].region;
          p.material = int(SynthMaterial::Water);
          p.cls = 9;
          sigma = s_.regions[p.region - 1].roughness;
        } else {
          const SynthBuilding& b = s_.buildings[ret.index];
          p.region = b.regionId;
          p.cls = 6;
          if (ret.kind == SolidHit::Roof) {
            p.material = int(s_.regions[p.region - 1].material);
            sigma = s_.regions[p.region - 1].roughness;
          } else {
            p.material = int(SynthMaterial::Wall);
          }
        }
        cosInc = std::abs(hit.nx * d[0] + hit.ny * d[1] + hit.nz * d[2]);
        // Roughness: the rough surface lies sigma * noise (plus the mean offset) above the
        // smooth one at the hit's (x, y); the point takes that height there (a displacement
        // map: the surface truth is exactly z(x, y) = smooth + offset + sigma * noise(x, y)).
        dz = offset + sigma * synth::roughnessNoise(s_.noiseSeed, hx, hy);
      }
      // Range noise along the ray.
      p.x = hx + noise * d[0], p.y = hy + noise * d[1], p.z = o[2] + t * d[2] + dz + noise * d[2];
      if (ret.kind < 0) p.cls = vegetationClass(p.z - s_.terrain(p.x, p.y));
      reflectance = synthMaterialInfo(SynthMaterial(p.material)).reflectance;
      p.intensity =
          std::clamp(65535.0 * reflectance * ret.energy * (0.3 + 0.7 * cosInc), 0.0, 65535.0);
      if (p.x < 0 || p.x >= L || p.y < 0 || p.y >= L) continue;
      pts[kept++] = p;
    }
    // Returns outside the scene are dropped; return numbers count the kept returns.
    for (int r = 0; r < kept; ++r) {
      const Point& p = pts[r];
      pushPoint(out.cloud, p.x + opt.originE, p.y + opt.originN, p.z,
                std::uint16_t(std::lround(p.intensity)), r + 1, kept, p.cls, gps, angleDeg,
                p.material, line + 1, p.region);
    }
    if (kept > 1) ++out.multi;
  }

  const SceneData& s_;
  const ScanPlan& p_;
  std::vector<CrownSpan> spans_;
  std::vector<Return> events_, returns_;
};

}  // namespace

SynthScanStats scanCity(const SyntheticCity& city,
                        const std::function<void(const PointCloud& chunk)>& sink) {
  const SceneData& s = city.data();
  const ScanPlan plan = planScan(s);
  SynthScanStats stats;
  stats.flightLines = plan.lines;
  stats.lineSpacing = plan.spacing;
  stats.swathWidth = plan.swath;
  stats.pulsesPerLinePerM2 = plan.lineDensity;
  struct Item {
    int line, j0, j1;
  };
  std::vector<Item> items;
  for (int k = 0; k < plan.lines; ++k)
    for (int j = 0; j < plan.scanLines; j += kScanLinesPerChunk)
      items.push_back({k, j, std::min(plan.scanLines, j + kScanLinesPerChunk)});
  const int threads = synth::threadCount(s.options.threads);
  const std::size_t batch = std::size_t(threads) * 4;
  Progress progress("synth: scanning", items.size());
  std::vector<ChunkResult> results(batch);
  for (std::size_t first = 0; first < items.size(); first += batch) {
    const std::size_t count = std::min(batch, items.size() - first);
    for (std::size_t k = 0; k < count; ++k) {
      results[k] = ChunkResult{};
      initChunk(results[k].cloud, city.crs());
    }
    synth::parallelRows(int(count), threads, [&](int k) {
      Scanner local(s, plan);
      const Item& it = items[first + k];
      local.scanChunk(it.line, it.j0, it.j1, results[k]);
    });
    for (std::size_t k = 0; k < count; ++k) {
      stats.pulses += results[k].pulses;
      stats.multiReturnPulses += results[k].multi;
      stats.points += results[k].cloud.size();
      if (!results[k].cloud.empty()) sink(results[k].cloud);
    }
    progress.update(first + count);
  }
  progress.finish();
  return stats;
}

PointCloud scanCityToCloud(const SyntheticCity& city, SynthScanStats* stats) {
  PointCloud all;
  initChunk(all, city.crs());
  auto append = [&all](const PointCloud& c) {
    auto cat = [](auto& dst, const auto& src) { dst.insert(dst.end(), src.begin(), src.end()); };
    cat(all.x, c.x), cat(all.y, c.y), cat(all.z, c.z), cat(all.intensity, c.intensity);
    cat(all.returnNumber, c.returnNumber), cat(all.numberOfReturns, c.numberOfReturns);
    cat(all.classification, c.classification), cat(all.gpsTime, c.gpsTime);
    cat(all.scanAngleDeg, c.scanAngleDeg), cat(all.userData, c.userData);
    cat(all.pointSourceId, c.pointSourceId), cat(all.extra[0].values, c.extra[0].values);
  };
  const SynthScanStats st = scanCity(city, append);
  if (stats) *stats = st;
  return all;
}

}  // namespace lisar
