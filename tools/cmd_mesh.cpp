// lisar mesh INPUT -o OUT.ply|OUT.obj: a TIN within --max-error of every sample of a height
// raster (DTM/DSM: GeoTIFF, PNG16, EXR) or of a DSM made from a point cloud's first returns.
#include <algorithm>
#include <cctype>
#include <cstdio>
#include <filesystem>
#include <memory>

#include "command_registry.hpp"
#include "lisar/core/json_options.hpp"
#include "lisar/mesh/face_attributes.hpp"
#include "lisar/core/error.hpp"
#include "lisar/lidar/dsm.hpp"
#include "lisar/lidar/io.hpp"
#include "lisar/mesh/cityjson.hpp"
#include "lisar/mesh/obj_io.hpp"
#include "lisar/mesh/ply_io.hpp"
#include "lisar/mesh/raster_mesh.hpp"

namespace {

struct Opts {
  std::string in, out, materials, holes = "bridge", lod, band = "X", terrain;
  bool separate = false;
  double maxError = 1.0, resolution = 1.0;
  std::size_t maxTriangles = 0;
  bool walls = false, noRemoval = false, ascii = false;
  lisar::RasterMeshOptions mesh;
};

std::string lowerExtension(const std::filesystem::path& p) {
  std::string e = p.extension().string();
  std::transform(e.begin(), e.end(), e.begin(), [](unsigned char c) { return std::tolower(c); });
  return e;
}

lisar::tools::Action setup(CLI::App& sub) {
  auto o = std::make_shared<Opts>();
  sub.add_option(
         "input", o->in,
         "Height raster (.tif, .png 16-bit, .exr), point cloud (.las, .pcd: a DSM from "
         "first returns at --resolution), or a city model to convert (.json CityJSON, .obj)")
      ->required();
  sub.add_option("-o,--output", o->out, "Mesh: .ply (binary, face material) or .obj (+ .mtl)")
      ->required();
  sub.add_option("--max-error", o->maxError, "Vertical tolerance M (m): every sample within M")
      ->capture_default_str();
  sub.add_option("--max-triangles", o->maxTriangles,
                 "Triangle budget (0: none); when it stops the mesher the error reached is shown")
      ->capture_default_str();
  sub.add_option("--materials", o->materials,
                 "Class raster (GeoTIFF): face material = class at the face centroid; or a "
                 "`lisar roughness` output folder: material, roughness and speckle fraction per "
                 "face from material_<band>.tif, sigma_h.tif and materials.json");
  sub.add_option("--band", o->band, "Band of the roughness materials with --materials DIR")
      ->capture_default_str();
  sub.add_option("--material", o->mesh.material, "Material id where no class raster applies")
      ->capture_default_str();
  sub.add_flag("--walls", o->walls, "Make steep facets vertical walls (see --wall-height)");
  sub.add_option("--wall-height", o->mesh.wall.minHeight,
                 "Walls: minimum height range of a facet (m)")
      ->capture_default_str();
  sub.add_option("--wall-slope", o->mesh.wall.minSlopeDeg, "Walls: minimum facet slope (deg)")
      ->capture_default_str();
  sub.add_option("--holes", o->holes,
                 "Nodata: bridge (triangles span holes) or cut (leave out triangles over holes)")
      ->capture_default_str();
  sub.add_option("--tile-size", o->mesh.tileSize,
                 "Mesh tiles of N x N samples separately (shared, identical borders); 0: one")
      ->capture_default_str();
  sub.add_option("--resolution", o->resolution, "DSM cell (m) for point-cloud input")
      ->capture_default_str();
  sub.add_option("--lod", o->lod, "CityJSON: the LoD to take (default: each object's highest)");
  sub.add_flag("--no-removal", o->noRemoval, "Skip the redundant-vertex removal pass");
  sub.add_flag("--ascii", o->ascii, "ASCII PLY instead of binary");
  sub.add_option("--terrain", o->terrain,
                 "Also mesh this terrain raster (a DTM; same tolerance, no walls): one mesh with "
                 "both, or two files with --separate");
  sub.add_flag("--separate", o->separate,
               "With --terrain: the terrain goes to <OUT stem>_terrain<ext>, the city to OUT");
  return [o] {
    const std::string outExt = lowerExtension(o->out);
    if (outExt != ".ply" && outExt != ".obj")
      throw lisar::Error("mesh: output must end in .ply or .obj (got '" + o->out + "')");
    if (o->holes == "bridge")
      o->mesh.holes = lisar::Holes::Bridge;
    else if (o->holes == "cut")
      o->mesh.holes = lisar::Holes::Cut;
    else
      throw lisar::Error("mesh: --holes must be bridge or cut (got '" + o->holes + "')");
    o->mesh.tin.maxError = o->maxError;
    o->mesh.tin.maxTriangles = o->maxTriangles;
    o->mesh.tin.removeRedundant = !o->noRemoval;
    o->mesh.walls = o->walls;
    const std::string inExt = lowerExtension(o->in);
    auto write = [&](const lisar::TriangleMesh& mesh) {
      if (outExt == ".obj")
        lisar::writeObj(o->out, mesh);
      else
        lisar::writePly(o->out, mesh,
                        o->ascii ? lisar::PlyEncoding::Ascii : lisar::PlyEncoding::Binary);
    };
    if (inExt == ".obj") {  // an OBJ city model: converted (materials from usemtl)
      const lisar::TriangleMesh mesh = lisar::readObj(o->in);
      write(mesh);
      std::printf("mesh: OBJ %zu triangles, %zu vertices\n", mesh.faceCount(), mesh.vertexCount());
      return 0;
    }
    if (inExt == ".json") {
      lisar::CityJsonOptions city;
      city.lod = o->lod;
      lisar::CityJsonReport report;
      const lisar::TriangleMesh mesh = lisar::readCityJson(o->in, city, &report);
      write(mesh);
      std::printf(
          "mesh: CityJSON %s, %zu objects (%zu skipped), %zu polygons -> %zu triangles, %zu "
          "vertices; materials 1 roof, 2 wall, 3 ground, 4 other, 0 none\n",
          report.version.c_str(), report.objects, report.skippedObjects, report.polygons,
          mesh.faceCount(), mesh.vertexCount());
      return 0;
    }
    lisar::RasterF heights;
    if (inExt == ".las" || inExt == ".laz" || inExt == ".pcd") {
      lisar::DsmOptions dsm;
      dsm.resolution = o->resolution;
      heights = lisar::buildDsm(lisar::readPointCloud(o->in), dsm);
    } else {
      heights = lisar::readRasterF(o->in);
    }
    lisar::RasterF classes, sigma;
    lisar::FaceAttributeSources faceSources;
    const bool roughnessDir =
        !o->materials.empty() && std::filesystem::is_directory(o->materials);
    if (roughnessDir) {
      const std::filesystem::path dir(o->materials);
      classes = lisar::readRasterF(dir / ("material_" + o->band + ".tif"));
      sigma = lisar::readRasterF(dir / "sigma_h.tif");
      const auto doc = lisar::readJsonFile((dir / "materials.json").string());
      for (const auto& m : doc.at("materials")) faceSources.dominantByMaterial.push_back(m.at("dominant"));
      faceSources.material = &classes;
      faceSources.roughness = &sigma;
      faceSources.fallbackMaterial = o->mesh.material;
    } else if (!o->materials.empty()) {
      classes = lisar::readRasterF(o->materials);
      o->mesh.classes = &classes;
    }
    lisar::RasterMeshReport report;
    lisar::TriangleMesh mesh = lisar::meshFromRaster(heights, o->mesh, &report);
    if (roughnessDir) lisar::assignFaceAttributes(mesh, faceSources);
    if (o->separate && o->terrain.empty())
      throw lisar::Error("mesh: --separate needs --terrain DTM");
    if (!o->terrain.empty()) {
      const lisar::RasterF dtm = lisar::readRasterF(o->terrain);
      lisar::RasterMeshOptions terrainOptions = o->mesh;
      terrainOptions.walls = false;
      terrainOptions.classes = nullptr;
      lisar::RasterMeshReport terrainReport;
      lisar::TriangleMesh terrain = lisar::meshFromRaster(dtm, terrainOptions, &terrainReport);
      if (roughnessDir) lisar::assignFaceAttributes(terrain, faceSources);
      std::printf("mesh: terrain %s: %zu triangles, max error %.4f m\n", o->terrain.c_str(),
                  terrainReport.triangles, terrainReport.maxError);
      if (o->separate) {
        const std::filesystem::path cityPath(o->out);
        const auto terrainPath = cityPath.parent_path() /
                                 (cityPath.stem().string() + "_terrain" + cityPath.extension().string());
        const std::string cityOut = o->out;
        o->out = terrainPath.string();
        write(terrain);
        o->out = cityOut;
      } else {
        mesh.append(terrain);
      }
    }
    write(mesh);
    std::printf(
        "mesh: %d x %d samples -> %zu triangles, %zu vertices (%zu tile%s); max error %.4f m, "
        "RMS %.4f m over %zu samples; %.3f s\n",
        heights.cols, heights.rows, report.triangles, report.vertices, report.tiles,
        report.tiles == 1 ? "" : "s", report.maxError, report.rmsError, report.samples,
        report.seconds);
    if (report.budgetReached)
      std::printf("mesh: the triangle budget stopped refinement at max error %.4f m (> %.4f)\n",
                  report.errorReached, o->maxError);
    if (o->walls) std::printf("mesh: %zu wall triangles\n", report.wallTriangles);
    if (report.cutTriangles)
      std::printf("mesh: %zu triangles over nodata left out\n", report.cutTriangles);
    return 0;
  };
}

lisar::tools::Command reg{"mesh", "TIN mesh (PLY/OBJ) within a vertical error of a height raster",
                          setup};

}  // namespace
