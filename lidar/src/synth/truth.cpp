// Ground truth of the synthetic city: DTM / DSM / region rasters, region and material tables,
// building footprints (GeoJSON), the scene mesh (PLY), and writeCity.
#include <cmath>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "lisar/core/atomic_file.hpp"
#include "lisar/core/error.hpp"
#include "lisar/lidar/io.hpp"
#include "lisar/mesh/ply_io.hpp"
#include "synth_internal.hpp"

namespace lisar {

namespace {

using synth::SceneData;

template <class T>
Raster<T> emptyGrid(const SceneData& s) {
  Raster<T> r(s.gridCols, s.gridRows);
  const double cell = s.options.truthCell;
  r.transform =
      GeoTransform::northUp(s.options.originE, s.options.originN + s.gridRows * cell, cell);
  r.crsWkt = s.crs.wkt();
  return r;
}

RasterF heightGrid(const SceneData& s, bool surface, const SyntheticCity& city) {
  RasterF r = emptyGrid<float>(s);
  const double cell = s.options.truthCell;
  synth::parallelRows(r.rows, s.options.threads, [&](int row) {
    const double y = (r.rows - row - 0.5) * cell;
    for (int c = 0; c < r.cols; ++c) {
      const double x = (c + 0.5) * cell;
      r.at(c, row) = float(surface ? city.surfaceHeight(x, y) : s.dtm(x, y));
    }
  });
  return r;
}

std::string fixed(double v, int digits) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}

double mm(double v) { return std::round(v * 1000.0) / 1000.0; }

// ---- Mesh pieces (local coordinates; shifted to real ones at the end)
struct MeshBuilder {
  TriangleMesh mesh;
  std::uint32_t vertex(double x, double y, double z) {
    mesh.vertices.push_back({x, y, z});
    return std::uint32_t(mesh.vertices.size() - 1);
  }
  void face(std::uint32_t a, std::uint32_t b, std::uint32_t c, SynthMaterial m, double rough) {
    mesh.faces.push_back({a, b, c});
    mesh.material.push_back(std::int32_t(m));
    mesh.roughness.push_back(float(rough));
  }
  // Convex polygon as a fan (counter-clockwise seen from the side its normal points to).
  void polygon(const std::vector<std::array<double, 3>>& p, SynthMaterial m, double rough) {
    const std::uint32_t first = std::uint32_t(mesh.vertices.size());
    for (const auto& v : p) vertex(v[0], v[1], v[2]);
    for (std::size_t k = 1; k + 1 < p.size(); ++k)
      face(first, first + std::uint32_t(k), first + std::uint32_t(k + 1), m, rough);
  }
};

void meshTerrain(const SceneData& s, MeshBuilder& mb) {
  const double L = s.options.extent;
  const int n = std::max(1, int(std::ceil(L / s.options.meshCell - 1e-9)));
  const double cell = L / n;
  const std::uint32_t base = std::uint32_t(mb.mesh.vertices.size());
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i) mb.vertex(i * cell, j * cell, s.dtm(i * cell, j * cell));
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      const int id = s.regionAt((i + 0.5) * cell, (j + 0.5) * cell);
      const SynthRegion& r = s.regions[id - 1];
      // Under a building the ground is hidden; it keeps the block's base material.
      const SynthRegion& ground =
          r.className == "building"
              ? s.regions[s.blocks[s.blockIndexAt((i + 0.5) * cell, (j + 0.5) * cell)].baseRegion -
                          1]
              : r;
      const SynthMaterial m =
          ground.material == SynthMaterial::Water || ground.material == SynthMaterial::Foliage
              ? ground.floorMaterial
              : ground.material;
      const double rough = ground.floorRoughness;
      const std::uint32_t v00 = base + std::uint32_t(j * (n + 1) + i), v10 = v00 + 1,
                          v01 = v00 + std::uint32_t(n + 1), v11 = v01 + 1;
      mb.face(v00, v10, v11, m, rough);
      mb.face(v00, v11, v01, m, rough);
    }
}

void meshBuilding(const SceneData& s, int index, MeshBuilder& mb) {
  const synth::BuildingGeometry& g = s.geometry[index];
  const SynthBuilding& b = s.buildings[index];
  const SynthRegion& region = s.regions[b.regionId - 1];
  const synth::Frame& f = g.frame;
  double zBottom = 1e300;
  for (int pi : g.pieces) zBottom = std::min(zBottom, s.pieces[pi].zBottom);
  auto at = [&](double u, double v, double z) {
    const auto w = f.world(u, v);
    return std::array<double, 3>{w[0], w[1], z};
  };
  // Roofs: each piece's planes over its rectangle (gable: two slopes; hip: two trapezoids and
  // two triangles).
  for (int pi : g.pieces) {
    const synth::Piece& p = s.pieces[pi];
    auto roof = [&](double u, double v) { return at(u, v, p.roofAt(u, v)); };
    const double vm = 0.5 * (p.v0 + p.v1);
    if (b.roofType == "flat") {
      mb.polygon({roof(p.u0, p.v0), roof(p.u1, p.v0), roof(p.u1, p.v1), roof(p.u0, p.v1)},
                 region.material, region.roughness);
    } else if (b.roofType == "gable") {
      mb.polygon({roof(p.u0, p.v0), roof(p.u1, p.v0), roof(p.u1, vm), roof(p.u0, vm)},
                 region.material, region.roughness);
      mb.polygon({roof(p.u0, vm), roof(p.u1, vm), roof(p.u1, p.v1), roof(p.u0, p.v1)},
                 region.material, region.roughness);
    } else {
      const double hv = 0.5 * (p.v1 - p.v0);
      const double ra = p.u0 + hv, rb = p.u1 - hv;  // ridge ends (length >= width)
      mb.polygon({roof(p.u0, p.v0), roof(p.u1, p.v0), roof(rb, vm), roof(ra, vm)}, region.material,
                 region.roughness);
      mb.polygon({roof(p.u1, p.v1), roof(p.u0, p.v1), roof(ra, vm), roof(rb, vm)}, region.material,
                 region.roughness);
      mb.polygon({roof(p.u0, p.v1), roof(p.u0, p.v0), roof(ra, vm)}, region.material,
                 region.roughness);
      mb.polygon({roof(p.u1, p.v0), roof(p.u1, p.v1), roof(rb, vm)}, region.material,
                 region.roughness);
    }
  }
  // Walls along the footprint rings, up to the roof's edge (a gable end rises to the ridge).
  const synth::Piece& first = s.pieces[g.pieces.front()];
  for (const auto& ring : g.localRings)
    for (std::size_t k = 0; k < ring.size(); ++k) {
      const auto& a = ring[k];
      const auto& c = ring[(k + 1) % ring.size()];
      auto top = [&](double u, double v) {
        for (int pi : g.pieces) {
          const synth::Piece& p = s.pieces[pi];
          if (u >= p.u0 - 1e-9 && u <= p.u1 + 1e-9 && v >= p.v0 - 1e-9 && v <= p.v1 + 1e-9)
            return p.roofAt(u, v);
        }
        return b.eaveZ;
      };
      std::vector<std::array<double, 3>> wall{at(a[0], a[1], zBottom), at(c[0], c[1], zBottom),
                                              at(c[0], c[1], top(c[0], c[1]))};
      const double vm = 0.5 * (first.v0 + first.v1);
      if (b.roofType == "gable" && a[0] == c[0] && (a[1] - vm) * (c[1] - vm) < 0)
        wall.push_back(at(a[0], vm, top(a[0], vm)));
      wall.push_back(at(a[0], a[1], top(a[0], a[1])));
      mb.polygon(wall, SynthMaterial::Wall, 0.01);
    }
}

void meshCrown(const synth::Crown& c, double roughness, MeshBuilder& mb) {
  constexpr int kSegments = 10, kStacks = 6;
  const std::uint32_t top = mb.vertex(c.cx, c.cy, c.cz + c.c);
  std::uint32_t ringStart = 0;
  for (int st = 1; st < kStacks; ++st) {
    const double phi = M_PI * st / kStacks;
    const std::uint32_t start = std::uint32_t(mb.mesh.vertices.size());
    if (st == 1) ringStart = start;
    for (int sg = 0; sg < kSegments; ++sg) {
      const double th = 2 * M_PI * sg / kSegments;
      mb.vertex(c.cx + c.a * std::sin(phi) * std::cos(th),
                c.cy + c.a * std::sin(phi) * std::sin(th), c.cz + c.c * std::cos(phi));
    }
  }
  const std::uint32_t bottom = mb.vertex(c.cx, c.cy, c.cz - c.c);
  auto ringVertex = [&](int st, int sg) {
    return ringStart + std::uint32_t((st - 1) * kSegments + (sg % kSegments));
  };
  for (int sg = 0; sg < kSegments; ++sg) {
    mb.face(top, ringVertex(1, sg), ringVertex(1, sg + 1), SynthMaterial::Foliage, roughness);
    mb.face(bottom, ringVertex(kStacks - 1, sg + 1), ringVertex(kStacks - 1, sg),
            SynthMaterial::Foliage, roughness);
    for (int st = 1; st < kStacks - 1; ++st) {
      mb.face(ringVertex(st, sg), ringVertex(st + 1, sg), ringVertex(st + 1, sg + 1),
              SynthMaterial::Foliage, roughness);
      mb.face(ringVertex(st, sg), ringVertex(st + 1, sg + 1), ringVertex(st, sg + 1),
              SynthMaterial::Foliage, roughness);
    }
  }
}

std::string regionsCsv(const SceneData& s) {
  std::string out =
      "id,name,class_name,asprs_class,rms_roughness_m,area_m2,material_id,material,"
      "floor_material_id,floor_rms_roughness_m,mean_offset_m\n";
  for (const SynthRegion& r : s.regions)
    out += concat(r.id, ',', r.name, ',', r.className, ',', r.asprsClass, ',',
                  fixed(r.roughness, 4), ',', fixed(r.area, 2), ',', int(r.material), ',',
                  synthMaterialInfo(r.material).name, ',', int(r.floorMaterial), ',',
                  fixed(r.floorRoughness, 4), ',', fixed(r.meanOffset, 4), '\n');
  return out;
}

std::string materialsCsv() {
  std::string out = "id,name,asprs_class,reflectance\n";
  for (int m = 0; m < kSynthMaterialCount; ++m) {
    const SynthMaterialInfo& info = synthMaterialInfo(SynthMaterial(m));
    out += concat(m, ',', info.name, ',', info.asprsClass, ',', fixed(info.reflectance, 2), '\n');
  }
  return out;
}

std::string buildingsGeoJson(const SceneData& s) {
  using Json = nlohmann::ordered_json;
  Json fc = {{"type", "FeatureCollection"}, {"name", "buildings"}};
  if (const auto epsg = s.crs.epsg())
    fc["crs"] = {{"type", "name"},
                 {"properties", {{"name", concat("urn:ogc:def:crs:EPSG::", *epsg)}}}};
  Json features = Json::array();
  for (const SynthBuilding& b : s.buildings) {
    Json rings = Json::array();
    for (const auto& ring : b.rings) {
      Json coords = Json::array();
      for (const auto& p : ring)
        coords.push_back({mm(p[0] + s.options.originE), mm(p[1] + s.options.originN)});
      coords.push_back(coords.front());  // GeoJSON rings are closed
      rings.push_back(coords);
    }
    features.push_back({{"type", "Feature"},
                        {"properties",
                         {{"id", b.id},
                          {"region_id", b.regionId},
                          {"kind", b.kind},
                          {"roof_type", b.roofType},
                          {"ground_z", mm(b.groundZ)},
                          {"eave_z", mm(b.eaveZ)},
                          {"top_z", mm(b.topZ)},
                          {"height_m", mm(b.height())},
                          {"eave_height_m", mm(b.eaveZ - b.groundZ)},
                          {"roof_pitch_deg", mm(b.pitchDeg)}}},
                        {"geometry", {{"type", "Polygon"}, {"coordinates", rings}}}});
  }
  fc["features"] = features;
  return fc.dump(1) + "\n";
}

std::string synthJson(const SceneData& s, const SynthScanStats& st) {
  const SynthOptions& o = s.options;
  nlohmann::ordered_json j = {{"seed", o.seed},
                              {"extent_m", o.extent},
                              {"density_pulses_per_m2", o.density},
                              {"crs", o.crs},
                              {"origin", {o.originE, o.originN}},
                              {"base_elevation_m", o.baseElevation},
                              {"altitude_m", o.altitude},
                              {"scan_half_angle_deg", o.scanHalfAngleDeg},
                              {"overlap", o.overlap},
                              {"speed_m_per_s", o.speed},
                              {"range_noise_m", o.rangeNoise},
                              {"min_return_separation_m", o.minReturnSeparation},
                              {"max_returns", o.maxReturns},
                              {"water_dropout", o.waterDropout},
                              {"truth_cell_m", o.truthCell},
                              {"mesh_cell_m", o.meshCell},
                              {"flight_lines", st.flightLines},
                              {"line_spacing_m", st.lineSpacing},
                              {"swath_width_m", st.swathWidth},
                              {"pulses", st.pulses},
                              {"points", st.points},
                              {"multi_return_pulses", st.multiReturnPulses},
                              {"buildings", s.buildings.size()},
                              {"trees", s.crowns.size()},
                              {"regions", s.regions.size()}};
  return j.dump(1) + "\n";
}

}  // namespace

RasterF SyntheticCity::dtm() const { return heightGrid(*data_, false, *this); }
RasterF SyntheticCity::dsm() const { return heightGrid(*data_, true, *this); }

Raster<std::int32_t> SyntheticCity::regionRaster() const {
  Raster<std::int32_t> r = emptyGrid<std::int32_t>(*data_);
  r.values = data_->regionGrid;
  return r;
}

TriangleMesh SyntheticCity::mesh() const {
  const SceneData& s = *data_;
  MeshBuilder mb;
  meshTerrain(s, mb);
  for (int b = 0; b < int(s.buildings.size()); ++b) meshBuilding(s, b, mb);
  for (const synth::Crown& c : s.crowns) meshCrown(c, s.regions[c.region - 1].roughness, mb);
  for (auto& v : mb.mesh.vertices) v[0] += s.options.originE, v[1] += s.options.originN;
  mb.mesh.crsWkt = s.crs.wkt();
  return std::move(mb.mesh);
}

SynthScanStats writeCity(const SyntheticCity& city, const std::filesystem::path& dir) {
  const SceneData& s = city.data();
  const std::filesystem::path truth = dir / "truth";
  ensureDirectory(truth);
  writeGeoTiff(truth / "dtm.tif", city.dtm());
  writeGeoTiff(truth / "dsm.tif", city.dsm());
  writeGeoTiff(truth / "regions.tif", city.regionRaster());
  writeFileAtomic(truth / "regions.csv", regionsCsv(s));
  writeFileAtomic(truth / "materials.csv", materialsCsv());
  writeFileAtomic(truth / "buildings.geojson", buildingsGeoJson(s));
  writePly(truth / "scene.ply", city.mesh());
  // The cloud streams to the file chunk by chunk (bounded memory); offset = the origin, so
  // the integers are small and the same scene at another origin quantises identically.
  // The creation date is fixed (the scan's date: GPS time 3e8 s is 2019-07-09), so the same
  // options give the same bytes.
  PointCloud layout;
  layout.crs = city.crs();
  layout.extra.push_back({"region_id", "true region id (regions.csv)", 6, {}, std::nullopt});
  LasWriteOptions lo;
  lo.offset = std::array<double, 3>{s.options.originE, s.options.originN, 0.0};
  lo.systemId = "SIMULATION";
  lo.generatingSoftware = "lisar synth";
  lo.creationYear = 2019;
  lo.creationDay = 190;
  lo.adjustedGpsTime = true;
  LasStreamWriter las(dir / "cloud.las", layout, lo);
  const SynthScanStats stats =
      scanCity(city, [&las](const PointCloud& chunk) { las.append(chunk); });
  las.finish();
  writeFileAtomic(truth / "synth.json", synthJson(s, stats));
  return stats;
}

}  // namespace lisar
