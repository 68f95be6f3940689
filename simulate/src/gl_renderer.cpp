// The OpenGL/EGL SAR renderer (DESIGN.md, "Radiometry", suggested renderer): the scene is
// rasterised from the sensor by an orthographic camera whose image plane is spanned by azimuth f
// and elevation e, at k x the SAR sampling in azimuth. Each sensor-view sample stores the id of
// the nearest triangle and its depth d = -u.p (read back from the depth buffer); everything else
// is a per-triangle constant for flat triangles, so the samples are scattered into the SAR grid
// on the CPU, where sample (x, y, d) lands at azimuth x and range d. Passes per view tile:
//   1. visible: nearest surface (two-sided): single bounce, local incidence, height, layover;
//   2. peel: the nearest front-facing surface behind the visible one: marks shadowed cells
//      (only front faces hidden at some sample are drawn; skipped when `shadow` is off);
//   3. double bounce: the mirror images of the non-ground faces in the ground plane, where the
//      visible hit is mirror-plane ground or nothing (the ray met no real facet first): the
//      sample went sensor -> ground -> facet and returns at (r(P) + r(P')) / 2 = range of the
//      point's foot in the ground plane (only mirrored faces near such samples are drawn).
//      With a per-vertex ground height (TriangleMesh::groundZ) the plane is local: each vertex
//      is mirrored in its own ground height, a face is ground when every vertex lies within the
//      tolerance of its own, and the foot is taken at the face's ground interpolated at the
//      sample (affine over the mirrored face's view position); a mirrored point nearer than the
//      visible ground counts nothing (the ray has not reached the ground yet).
//      Both reciprocal orders: the pass finds sensor -> ground -> facet; the reverse order
//      (sensor -> facet -> ground -> sensor, the same length and by reciprocity the same
//      strength) is added as a factor 2 (4 with coherent summation: the two in phase). The
//      return leg is checked: a mirrored sample whose real facet point is hidden from the
//      sensor in the visible pass (the back wall seen from inside) counts nothing.
//   4. (bounce_method "traced", instead of 3) from every visible sample the specular path is
//      followed with Embree up to max_bounces surfaces (bounce_tracer.hpp).
// The scatter of one pass runs on worker threads while the GL thread draws the next; it is split
// by grid rows, so the image is the same bits for any number of threads (the traced returns,
// which land on other rows, are collected per range of view columns and added in their order).
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstring>
#include <limits>
#include <optional>
#include <thread>

#include "bounce_tracer.hpp"
#include "gl_context.hpp"
#include "lisar/core/error.hpp"
#include "lisar/simulate/renderer.hpp"
#include "parallel.hpp"

namespace lisar {

namespace {

using Clock = std::chrono::steady_clock;
double seconds(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

double dot(const Vec3& a, const Vec3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

// The depth written is the window z = (d - dLo) / (dHi - dLo) of the orthographic projection,
// d = -u.p; it is read back from the depth buffer, so each pass writes one colour (the face id).
const char* kVertexShader = R"(#version 450 core
layout(location = 0) in vec3 position;  // relative to the scene origin
layout(location = 1) in float groundZ2;  // per vertex: twice its local ground height (relative)
uniform mat4 clipFromScene;
uniform float mirrorZ2;  // twice the ground height (relative)
uniform int mirrored;
uniform int localGround;  // 1: mirror in groundZ2, 0: in mirrorZ2
void main() {
  vec3 p = position;
  if (mirrored == 1) p.z = (localGround == 1 ? groundZ2 : mirrorZ2) - p.z;
  gl_Position = clipFromScene * vec4(p, 1.0);
}
)";

const char* kFragmentShader = R"(#version 450 core
uniform uint idBase;
uniform int peel;
uniform float peelEpsilon;  // window-depth units
layout(binding = 0) uniform sampler2D visibleDepth;
layout(location = 0) out uint faceId;
void main() {
  if (peel == 1) {
    float visible = texelFetch(visibleDepth, ivec2(gl_FragCoord.xy), 0).r;
    if (gl_FragCoord.z <= visible + peelEpsilon) discard;
  }
  faceId = idBase + uint(gl_PrimitiveID) + 1u;
}
)";

constexpr std::uint32_t kMirroredBit = 0x80000000u;
constexpr std::size_t kOutside = ~std::size_t(0);
constexpr int kOpenBlock = 16;  // block side of the mirrored-face cull's coarse test

// Everything the scatter needs, computed once per render in double.
struct PreparedScene {
  Vec3 origin{};                // subtracted from every vertex before float conversion
  std::vector<float> vertices;  // relative, xyz
  std::vector<std::uint32_t> visibleIdx, frontIdx, doubleIdx;     // index buffers (3 per face)
  std::vector<std::uint32_t> visibleFace, frontFace, doubleFace;  // primitive -> face
  std::vector<std::uint32_t> frontVisible;  // per front entry: its entry in visibleFace
  // Per face (pixel units: power per sample / cell area).
  std::vector<float> power, dominant, incidenceDeg, coverage, rangeWidth, doublePower;
  std::vector<std::uint8_t> layover, isGround;
  // Per entry of visibleFace / doubleFace: the area seen by the sensor (for the expected
  // sample count of a triangle cropped by an explicit grid).
  std::vector<float> projectedArea, projectedMirrorArea;
  double groundZRel = 0;
  // Local ground (only when the mesh has groundZ): per vertex, its ground height (relative) and
  // twice it as uploaded; per face, g = a x + b y + c over the mirrored face's view position
  // (x azimuth, y elevation, relative), for the foot of a double-bounce sample.
  std::vector<double> groundRel;
  std::vector<float> groundZ2;
  std::vector<std::array<float, 3>> footPlane;
  bool local() const { return !groundRel.empty(); }
  double groundOf(std::uint32_t v) const { return local() ? groundRel[v] : groundZRel; }
  // A vertex's z mirrored in its ground (the single plane when there is no local ground).
  double mirroredZ(std::uint32_t v) const { return 2 * groundOf(v) - vertices[3 * v + 2]; }
  std::size_t degenerate = 0, ground = 0;
};

struct View {
  double dx = 1, dy = 1;    // sample spacing in azimuth and elevation
  double xLo = 0, yLo = 0;  // relative view-plane coordinates of the first sample's corner
  double dLo = 0, dHi = 1;  // depth range
  long long cols = 0, rows = 0;
  double rangeEdgeRel = 0;  // range coordinate of the grid's first cell edge, minus s * dO
};

// Per-cell and per-sample buffers of the scatter besides the image's own layers; kept by the
// renderer between renders so that repeated renders (tiles of a city, benchmark runs) reuse the
// memory instead of faulting it in again.
struct Accumulators {
  std::vector<std::uint8_t> occluded;  // per cell: an occluded front surface falls here
  std::vector<float> countDouble;      // per cell: double-bounce samples
  std::vector<double> rowOutside[3];   // per grid row and pass: power beyond the range ends
  std::vector<std::uint32_t> ids[3];   // per sample of a tile and pass: face id
  std::vector<float> depths[3];        // and window depth
  std::vector<std::uint32_t> seen;     // per visible entry: samples where it is visible
  std::vector<std::uint32_t> peelIdx, peelFace;      // the shadow pass's index list, prim -> face
  std::vector<std::uint32_t> mirrorIdx, mirrorFace;  // the same for the double-bounce pass
  std::vector<std::uint8_t> mirrorKeep;              // per double entry: drawn in this tile
  std::vector<std::uint16_t> openPrefix;  // per tile row: prefix counts of ground/empty samples
  std::vector<std::uint8_t> openBlocks;   // per 16 x 16 block of a tile: any such sample
  // Sub-pixel positions (psf_position "subpixel" only): per cell, the double bounce's sums of
  // power x offset (the single bounce's are in the image's own offset layers).
  std::vector<float> doubleAzimuth, doubleRange;
  // Shadow from range gaps (shadow_method "gaps"): per view column, the previous visible
  // sample's range and footprint width (pixels from the grid's edge; NaN: none, or an empty
  // sample since) and the largest footprint end so far.
  std::vector<double> gapX, gapW, gapHi;
  // Coherent summation: per cell, the complex sum of the returns' amplitudes sqrt(P) e^(i phi)
  // and their number, [0] of the visible scatter, [1] of the double bounce / traced returns.
  std::vector<float> coherentRe[2], coherentIm[2], coherentN[2];
};

class GlSarRenderer final : public SarRenderer {
 public:
  explicit GlSarRenderer(const GlRendererOptions& options)
      : options_(options), context_(options.device) {
    buildProgram();
  }
  ~GlSarRenderer() override {
    const auto& gl = context_.gl();
    context_.makeCurrent();
    releaseTargets();
    if (program_) gl.DeleteProgram(program_);
  }

  std::string description() const override { return context_.renderer(); }
  SarImage render(const TriangleMesh& mesh, const SensorConfig& sensor,
                  RenderStats* stats) override;

 private:
  void buildProgram();
  void ensureTargets(int width, int height);
  void releaseTargets();
  void checkGl(const char* where) const;
  enum class BounceMethod { None, Mirror, Traced };
  // The bounce method of this render (bounce_method "auto" decided here; the reason goes to the
  // stats); builds the Embree scene when the method, or the decision, needs it.
  BounceMethod chooseBounceMethod(const TriangleMesh& mesh, const SensorConfig& sensor,
                                  const SarGeometry& g, const PreparedScene& scene, int threads,
                                  RenderStats& stats);
  void finishLayers(SarImage& image, const SensorConfig& sensor, double originZ, int threads);
  // One GL pass over a view tile (its viewport and clip matrix set): clear, draw `count`
  // indices of `indexBuffer` (the shadow pass with the peel test against the visible pass's
  // depth; the mirrored pass mirrored, ids from kMirroredBit), read ids and depths back into
  // the pass's slot of the accumulators.
  enum class Pass { Visible = 0, Shadow = 1, Mirrored = 2 };
  void drawPass(Pass pass, GLuint indexBuffer, std::size_t count, int tw, int th,
                RenderStats& stats);

  GlRendererOptions options_;
  std::unique_ptr<detail::BounceTracer> tracer_;
  gl::Context context_;
  GLuint program_ = 0;
  GLint uPeel_ = -1, uMirrored_ = -1, uIdBase_ = -1;
  int targetW_ = 0, targetH_ = 0;
  Accumulators acc_;
  GLuint fbo_[2] = {0, 0}, idTex_[2] = {0, 0}, depthTex_[2] = {0, 0};
};

void GlSarRenderer::checkGl(const char* where) const {
  const GLenum error = context_.gl().GetError();
  if (error != GL_NO_ERROR)
    throw Error(concat("OpenGL: error 0x", std::hex, error, std::dec, " in ", where));
}

void GlSarRenderer::buildProgram() {
  const auto& gl = context_.gl();
  auto compile = [&](GLenum type, const char* source) {
    GLuint shader = gl.CreateShader(type);
    gl.ShaderSource(shader, 1, &source, nullptr);
    gl.CompileShader(shader);
    GLint ok = 0;
    gl.GetShaderiv(shader, GL_COMPILE_STATUS, &ok);
    if (!ok) {
      char log[2048] = {0};
      gl.GetShaderInfoLog(shader, sizeof(log), nullptr, log);
      throw Error(concat("OpenGL: shader compilation failed: ", log));
    }
    return shader;
  };
  const GLuint vs = compile(GL_VERTEX_SHADER, kVertexShader);
  const GLuint fs = compile(GL_FRAGMENT_SHADER, kFragmentShader);
  program_ = gl.CreateProgram();
  gl.AttachShader(program_, vs);
  gl.AttachShader(program_, fs);
  gl.LinkProgram(program_);
  gl.DeleteShader(vs);
  gl.DeleteShader(fs);
  GLint ok = 0;
  gl.GetProgramiv(program_, GL_LINK_STATUS, &ok);
  if (!ok) {
    char log[2048] = {0};
    gl.GetProgramInfoLog(program_, sizeof(log), nullptr, log);
    throw Error(concat("OpenGL: shader link failed: ", log));
  }
  uPeel_ = gl.GetUniformLocation(program_, "peel");
  uMirrored_ = gl.GetUniformLocation(program_, "mirrored");
  uIdBase_ = gl.GetUniformLocation(program_, "idBase");
  checkGl("shader setup");
}

void GlSarRenderer::drawPass(Pass pass, GLuint indexBuffer, std::size_t count, int tw, int th,
                             RenderStats& stats) {
  const auto& gl = context_.gl();
  const auto r0 = Clock::now();
  const int slot = int(pass), peel = pass == Pass::Shadow ? 1 : 0;
  gl.BindFramebuffer(GL_FRAMEBUFFER, fbo_[pass == Pass::Visible ? 0 : 1]);
  const GLuint zeroId[4] = {0, 0, 0, 0};
  const GLfloat one = 1.0f;
  gl.ClearBufferuiv(GL_COLOR, 0, zeroId);
  gl.ClearBufferfv(GL_DEPTH, 0, &one);
  gl.Uniform1i(uPeel_, peel);
  if (peel) {
    gl.ActiveTexture(GL_TEXTURE0);
    gl.BindTexture(GL_TEXTURE_2D, depthTex_[0]);
  }
  if (count) {
    gl.Uniform1i(uMirrored_, pass == Pass::Mirrored ? 1 : 0);
    gl.Uniform1ui(uIdBase_, pass == Pass::Mirrored ? kMirroredBit : 0u);
    gl.BindBuffer(GL_ELEMENT_ARRAY_BUFFER, indexBuffer);
    gl.DrawElements(GL_TRIANGLES, static_cast<GLsizei>(count), GL_UNSIGNED_INT, nullptr);
  }
  gl.Finish();
  const auto r1 = Clock::now();
  gl.PixelStorei(GL_PACK_ALIGNMENT, 1);
  gl.ReadBuffer(GL_COLOR_ATTACHMENT0);
  gl.ReadPixels(0, 0, tw, th, GL_RED_INTEGER, GL_UNSIGNED_INT, acc_.ids[slot].data());
  gl.ReadPixels(0, 0, tw, th, GL_DEPTH_COMPONENT, GL_FLOAT, acc_.depths[slot].data());
  if (peel) gl.BindTexture(GL_TEXTURE_2D, 0);
  checkGl(pass == Pass::Mirrored ? "double-bounce pass" : peel ? "shadow pass" : "visibility pass");
  const auto r2 = Clock::now();
  stats.renderS += seconds(r0, r1);
  stats.readbackS += seconds(r1, r2);
}

void GlSarRenderer::releaseTargets() {
  const auto& gl = context_.gl();
  if (!targetW_) return;
  gl.DeleteFramebuffers(2, fbo_);
  gl.DeleteTextures(2, idTex_);
  gl.DeleteTextures(2, depthTex_);
  targetW_ = targetH_ = 0;
}

void GlSarRenderer::ensureTargets(int width, int height) {
  if (width == targetW_ && height == targetH_) return;
  releaseTargets();
  const auto& gl = context_.gl();
  gl.GenFramebuffers(2, fbo_);
  gl.GenTextures(2, idTex_);
  gl.GenTextures(2, depthTex_);
  for (int i = 0; i < 2; ++i) {
    auto texture = [&](GLuint tex, GLenum format) {
      gl.BindTexture(GL_TEXTURE_2D, tex);
      gl.TexStorage2D(GL_TEXTURE_2D, 1, format, width, height);
      gl.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
      gl.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
    };
    texture(idTex_[i], GL_R32UI);
    texture(depthTex_[i], GL_DEPTH_COMPONENT32F);
    gl.BindFramebuffer(GL_FRAMEBUFFER, fbo_[i]);
    gl.FramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_TEXTURE_2D, idTex_[i], 0);
    gl.FramebufferTexture2D(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_TEXTURE_2D, depthTex_[i], 0);
    const GLenum buffers[1] = {GL_COLOR_ATTACHMENT0};
    gl.DrawBuffers(1, buffers);
    if (gl.CheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE)
      throw Error(
          concat("OpenGL: framebuffer of ", width, " x ", height, " samples is incomplete"));
  }
  gl.BindTexture(GL_TEXTURE_2D, 0);
  checkGl("render targets");
  targetW_ = width;
  targetH_ = height;
}

GlSarRenderer::BounceMethod GlSarRenderer::chooseBounceMethod(const TriangleMesh& mesh,
                                                              const SensorConfig& sensor,
                                                              const SarGeometry& g,
                                                              const PreparedScene& scene,
                                                              int threads, RenderStats& stats) {
  const int bounces = sensor.bounces();
  if (bounces < 2) {
    stats.bounceMethod = "none";
    stats.bounceReason = "single bounce only (max_bounces 1)";
    return BounceMethod::None;
  }
  if (sensor.bounceMethod == "mirror") {
    stats.bounceMethod = "mirror";
    stats.bounceReason = "bounce_method \"mirror\"";
    return BounceMethod::Mirror;
  }
  // The Embree scene: the visible list's triangles (primitive = visible entry = face id - 1),
  // each with its own material's law and `dominant`.
  const auto b0 = Clock::now();
  const std::size_t n = scene.visibleFace.size();
  std::vector<detail::BounceSurface> surfaces(n);
  detail::parallelRanges(threads, n, 4096, [&](int, std::size_t b, std::size_t e) {
    for (std::size_t q = b; q < e; ++q) {
      const std::size_t fi = scene.visibleFace[q];
      const auto& face = mesh.faces[fi];
      const Vec3 &a = mesh.vertices[face[0]], &p1 = mesh.vertices[face[1]],
                 &p2 = mesh.vertices[face[2]];
      const Vec3 ab{p1[0] - a[0], p1[1] - a[1], p1[2] - a[2]},
          ac{p2[0] - a[0], p2[1] - a[1], p2[2] - a[2]};
      Vec3 nrm{ab[1] * ac[2] - ab[2] * ac[1], ab[2] * ac[0] - ab[0] * ac[2],
               ab[0] * ac[1] - ab[1] * ac[0]};
      const double len = std::sqrt(dot(nrm, nrm));
      const SarMaterial& m =
          sensor.materials[std::size_t(mesh.material.empty() ? 0 : mesh.material[fi])];
      detail::BounceSurface& sf = surfaces[q];
      sf.normal = {float(nrm[0] / len), float(nrm[1] / len), float(nrm[2] / len)};
      sf.reflect = float(std::min(1.0, m.s));
      sf.k = float(m.k), sf.b = float(m.b), sf.s = float(m.s), sf.invR = float(1.0 / m.r);
      sf.dominant = mesh.dominant.empty() ? float(m.dominant) : mesh.dominant[fi];
    }
  });
  if (!tracer_) tracer_ = std::make_unique<detail::BounceTracer>();
  tracer_->build(scene.vertices, scene.visibleIdx, std::move(surfaces));
  stats.embreeBuildS = seconds(b0, Clock::now());
  if (sensor.bounceMethod == "traced") {
    stats.bounceMethod = "traced";
    stats.bounceReason = "bounce_method \"traced\"";
    return BounceMethod::Traced;
  }
  if (bounces > 2) {
    stats.bounceMethod = "traced";
    stats.bounceReason = concat("auto: max_bounces ", bounces, " needs traced paths");
    return BounceMethod::Traced;
  }
  const auto [facing, tested] =
      detail::facingSteepFaces(*tracer_, g, scene.vertices, scene.visibleIdx);
  if (facing > 0) {
    stats.bounceMethod = "traced";
    stats.bounceReason = concat("auto: ", facing, " of ", tested,
                                " steep faces see another steep face along their specular "
                                "reflection (facade to facade: the ground mirror misses it)");
    return BounceMethod::Traced;
  }
  stats.bounceMethod = "mirror";
  stats.bounceReason = concat("auto: none of ", tested,
                              " steep faces sees another along its specular reflection "
                              "(ground-wall corners only: the ground mirror)");
  return BounceMethod::Mirror;
}

PreparedScene prepare(const TriangleMesh& mesh, const SensorConfig& sensor, const SarGeometry& g,
                      const View& view, double cellArea, double rangeSpacing, int threads) {
  PreparedScene scene;
  const std::size_t nv = mesh.vertices.size(), nf = mesh.faces.size();
  if (!mesh.material.empty() && mesh.material.size() != nf)
    throw Error(concat("mesh: ", mesh.material.size(), " material values for ", nf, " faces"));
  if (!mesh.dominant.empty() && mesh.dominant.size() != nf)
    throw Error(concat("mesh: ", mesh.dominant.size(), " dominant values for ", nf, " faces"));
  if (!mesh.groundZ.empty() && mesh.groundZ.size() != nv)
    throw Error(concat("mesh: ", mesh.groundZ.size(), " ground_z values for ", nv, " vertices"));
  double sum[3] = {0, 0, 0}, minZ = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < nv; ++i) {
    for (int k = 0; k < 3; ++k) {
      if (!std::isfinite(mesh.vertices[i][k]))
        throw Error(concat("mesh: vertex ", i, ": coordinate is not finite"));
      sum[k] += mesh.vertices[i][k];
    }
    minZ = std::min(minZ, mesh.vertices[i][2]);
  }
  if (sensor.originM)
    scene.origin = *sensor.originM;
  else if (nv)
    scene.origin = {sum[0] / nv, sum[1] / nv, sum[2] / nv};
  // Subtract in double first: float32 at UTM northings would lose half a metre.
  scene.vertices.resize(3 * nv);
  for (std::size_t i = 0; i < nv; ++i)
    for (int k = 0; k < 3; ++k) {
      scene.vertices[3 * i + k] = static_cast<float>(mesh.vertices[i][k] - scene.origin[k]);
    }
  const double groundZ = sensor.groundHeightM ? *sensor.groundHeightM : (nv ? minZ : 0.0);
  scene.groundZRel = groundZ - scene.origin[2];
  // Per-vertex ground: unknown (NaN) values fall back to the single plane.
  auto groundAbs = [&](std::uint32_t v) {
    return mesh.groundZ.empty() || std::isnan(mesh.groundZ[v]) ? groundZ : mesh.groundZ[v];
  };
  if (!mesh.groundZ.empty()) {
    scene.groundRel.resize(nv);
    scene.groundZ2.resize(nv);
    for (std::size_t i = 0; i < nv; ++i) {
      const double gv = groundAbs(std::uint32_t(i));
      if (!std::isfinite(gv)) throw Error(concat("mesh: vertex ", i, ": ground_z is not finite"));
      scene.groundRel[i] = gv - scene.origin[2];
      scene.groundZ2[i] = static_cast<float>(2 * scene.groundRel[i]);
    }
    if (sensor.bounces() >= 2) scene.footPlane.assign(nf, {0.f, 0.f, 0.f});
  }
  const double groundReflectivity =
      std::min(1.0, sensor.materials[static_cast<std::size_t>(sensor.groundMaterial)].s);
  const double sampleArea = view.dx * view.dy / cellArea;
  const double s = g.rangeScale;
  const bool peelShadow = sensor.shadow && sensor.shadowMethod == "peel";  // front lists needed
  const bool multiBounce = sensor.bounces() >= 2;
  // The mirror finds one order of each ground-facet path; its reciprocal adds the same power
  // (incoherent) or the same amplitude in phase (coherent: 4x the power of one order).
  const double reciprocalFactor = sensor.summation == "coherent" ? 4.0 : 2.0;

  scene.power.assign(nf, 0.f);
  scene.dominant.assign(nf, 0.f);
  scene.incidenceDeg.assign(nf, 0.f);
  scene.coverage.assign(nf, 0.f);
  scene.rangeWidth.assign(nf, 0.f);
  scene.doublePower.assign(nf, 0.f);
  scene.layover.assign(nf, 0);
  scene.isGround.assign(nf, 0);
  // Per face in parallel (each writes only its own entries; the first error in face order is
  // the one thrown), then the draw lists in face order.
  enum : std::uint8_t { kValid = 1, kFacing = 2, kGround = 4, kDouble = 8 };
  std::vector<std::uint8_t> kind(nf, 0);
  std::vector<float> seenArea(nf, 0.f), mirrorArea(nf, 0.f);
  auto faces = [&](int, std::size_t begin, std::size_t end) {
    for (std::size_t fi = begin; fi < end; ++fi) {
      const auto& face = mesh.faces[fi];
      for (std::uint32_t v : face)
        if (v >= nv)
          throw Error(
              concat("mesh: face ", fi, ": vertex index ", v, " out of range (", nv, " vertices)"));
      const int materialIndex = mesh.material.empty() ? 0 : mesh.material[fi];
      if (materialIndex < 0 || static_cast<std::size_t>(materialIndex) >= sensor.materials.size())
        throw Error(concat("mesh: face ", fi, ": material ", materialIndex,
                           " is not in the sensor's materials (", sensor.materials.size(),
                           " given)"));
      const SarMaterial& material = sensor.materials[static_cast<std::size_t>(materialIndex)];
      // The normal from the double coordinates: collinear input stays exactly degenerate.
      const Vec3 &a = mesh.vertices[face[0]], &b = mesh.vertices[face[1]],
                 &c = mesh.vertices[face[2]];
      const Vec3 ab{b[0] - a[0], b[1] - a[1], b[2] - a[2]},
          ac{c[0] - a[0], c[1] - a[1], c[2] - a[2]};
      Vec3 n{ab[1] * ac[2] - ab[2] * ac[1], ab[2] * ac[0] - ab[0] * ac[2],
             ab[0] * ac[1] - ab[1] * ac[0]};
      const double len = std::sqrt(dot(n, n));
      const double scale = std::max({dot(ab, ab), dot(ac, ac), 1e-300});
      if (!(len > 1e-12 * scale)) continue;  // zero area (repeated or collinear vertices)
      for (double& x : n) x /= len;
      const double nu = dot(n, g.u);
      const bool facing = nu > 0;  // the stored winding's normal points to the sensor
      const Vec3 no = facing ? n : Vec3{-n[0], -n[1], -n[2]};  // two-sided: oriented to the sensor
      const double cosl = std::max(std::abs(nu), 1e-9);
      double dominant = material.dominant;
      if (!mesh.dominant.empty()) {
        dominant = mesh.dominant[fi];
        if (!(dominant >= 0 && dominant <= 1))
          throw Error(concat("mesh: face ", fi, ": dominant ", dominant, " is not in [0, 1]"));
      }
      // Total power sigma0 A (pixel units); divided among the triangle's samples once they are
      // counted, so a fully visible triangle keeps its energy exactly at any sampling.
      const double area = 0.5 * len;
      seenArea[fi] = float(area * cosl);
      scene.power[fi] = static_cast<float>(material.sigma0(cosl) * area / cellArea);
      scene.dominant[fi] = static_cast<float>(dominant);
      scene.incidenceDeg[fi] = static_cast<float>(std::acos(std::min(1.0, cosl)) * 180.0 / M_PI);
      // Range covered per sample: |d(range)/d(elevation)| = s |n.e| / (n.u).
      const double ne = dot(no, g.e);
      scene.coverage[fi] = static_cast<float>(sampleArea * s * std::abs(ne) / cosl);
      scene.rangeWidth[fi] = static_cast<float>(view.dy * s * std::abs(ne) / cosl / rangeSpacing);
      scene.layover[fi] = ne < 0;
      kind[fi] = std::uint8_t(kValid | (facing ? kFacing : 0));
      bool isGround = true;
      for (std::uint32_t v : face)
        isGround =
            isGround && std::abs(mesh.vertices[v][2] - groundAbs(v)) <= sensor.groundToleranceM;
      if (isGround) {
        kind[fi] |= kGround;
        scene.isGround[fi] = 1;
      } else if (multiBounce) {
        // Ground then facet: the half vector of the pair of directions is -l, so the facet's
        // specular term is taken at N.H = -n.l; the sample area is that of the mirrored facet.
        // The law of a bounce (bounce_tracer.hpp) carries sqrt(cos_i cos_o): the two orders of
        // a corner are then equal, as reciprocity demands (ray intensity g s_w per sample).
        const double nh = -dot(no, g.l);
        const Vec3 mirroredNormal{n[0], n[1], -n[2]};
        const double cosMirror = std::max(std::abs(dot(mirroredNormal, g.u)), 1e-9);
        mirrorArea[fi] = float(area * cosMirror);
        if (nh > 0)
          scene.doublePower[fi] =
              static_cast<float>(reciprocalFactor * groundReflectivity * material.specular(nh) *
                                 std::sqrt(cosMirror * cosl) * area / cellArea);
        kind[fi] |= kDouble;
        if (scene.local()) {
          // The face's ground as an affine function of the mirrored face's view position
          // (exact for the vertices; an edge-on face, which gets no sample, takes the mean).
          double x[3], y[3], gz[3];
          for (int q = 0; q < 3; ++q) {
            const std::uint32_t v = face[q];
            const Vec3 p{scene.vertices[3 * v], scene.vertices[3 * v + 1], scene.mirroredZ(v)};
            x[q] = g.azimuth(p), y[q] = g.elevation(p), gz[q] = scene.groundRel[v];
          }
          const double x1 = x[1] - x[0], y1 = y[1] - y[0], x2 = x[2] - x[0], y2 = y[2] - y[0];
          const double g1 = gz[1] - gz[0], g2 = gz[2] - gz[0], det = x1 * y2 - x2 * y1;
          const double size = std::max({x1 * x1 + y1 * y1, x2 * x2 + y2 * y2, 1e-300});
          if (std::abs(det) > 1e-9 * size) {
            const double ga = (g1 * y2 - g2 * y1) / det, gb = (x1 * g2 - x2 * g1) / det;
            scene.footPlane[fi] = {float(ga), float(gb), float(gz[0] - ga * x[0] - gb * y[0])};
          } else {
            scene.footPlane[fi] = {0.f, 0.f, float((gz[0] + gz[1] + gz[2]) / 3)};
          }
        }
      }
    }
  };
  detail::parallelRanges(threads, nf, 4096, faces);
  for (std::size_t fi = 0; fi < nf; ++fi) {
    if (!(kind[fi] & kValid)) {
      ++scene.degenerate;
      continue;
    }
    const auto& face = mesh.faces[fi];
    const std::uint32_t tri[3] = {face[0], face[1], face[2]};
    scene.visibleIdx.insert(scene.visibleIdx.end(), tri, tri + 3);
    scene.visibleFace.push_back(static_cast<std::uint32_t>(fi));
    scene.projectedArea.push_back(seenArea[fi]);
    if ((kind[fi] & kFacing) && peelShadow) {
      scene.frontIdx.insert(scene.frontIdx.end(), tri, tri + 3);
      scene.frontFace.push_back(static_cast<std::uint32_t>(fi));
      scene.frontVisible.push_back(static_cast<std::uint32_t>(scene.visibleFace.size() - 1));
    }
    if (kind[fi] & kGround) ++scene.ground;
    if (kind[fi] & kDouble) {
      scene.projectedMirrorArea.push_back(mirrorArea[fi]);
      scene.doubleIdx.insert(scene.doubleIdx.end(), tri, tri + 3);
      scene.doubleFace.push_back(static_cast<std::uint32_t>(fi));
    }
  }
  return scene;
}

// Sample centres of the sensor view inside a triangle (occlusion ignored), counted on the CPU
// by rows: half-open spans [left, right) in azimuth and [bottom, top) in elevation, so
// triangles sharing an edge never count a sample twice. It matches the rasteriser's count up
// to samples exactly on an edge, and divides each triangle's power among its samples.
// With `any`, stops at the first row with a sample (the result is then 0 or that row's count).
std::uint32_t countSamples(const PreparedScene& scene, const std::array<std::uint32_t, 3>& face,
                           const SarGeometry& g, const View& view, bool mirrored,
                           bool any = false) {
  double x[3], y[3];
  for (int k = 0; k < 3; ++k) {
    const std::uint32_t v = face[k];
    Vec3 p{scene.vertices[3 * v], scene.vertices[3 * v + 1], scene.vertices[3 * v + 2]};
    if (mirrored) p[2] = scene.mirroredZ(v);
    x[k] = (g.azimuth(p) - view.xLo) / view.dx - 0.5;  // sample i sits at x = i
    y[k] = (g.elevation(p) - view.yLo) / view.dy - 0.5;
  }
  const double yLo = std::min({y[0], y[1], y[2]}), yHi = std::max({y[0], y[1], y[2]});
  const double jStart = std::max(0.0, std::ceil(yLo));
  const double jEnd = std::min(double(view.rows), std::ceil(yHi));  // exclusive
  std::uint64_t count = 0;
  for (double j = jStart; j < jEnd; ++j) {
    double left = INFINITY, right = -INFINITY;
    for (int e = 0; e < 3; ++e) {
      const int a = e, b = (e + 1) % 3;
      const double ya = y[a], yb = y[b];
      if ((ya <= j && j < yb) || (yb <= j && j < ya)) {
        const double t = (j - ya) / (yb - ya);
        const double xe = x[a] + t * (x[b] - x[a]);
        left = std::min(left, xe), right = std::max(right, xe);
      }
    }
    if (!(right > left)) continue;
    const double iStart = std::max(0.0, std::ceil(left));
    const double iEnd = std::min(double(view.cols), std::ceil(right));
    if (iEnd > iStart) {
      count += static_cast<std::uint64_t>(iEnd - iStart);
      if (any) break;
    }
  }
  return static_cast<std::uint32_t>(std::min<std::uint64_t>(count, 0xFFFFFFFFu));
}

// The sampling lattice, step 1: the sample spacing. k per azimuth cell exactly; in elevation
// enough that ground (range per elevation tan theta) and walls (cot theta) both get k samples
// per range cell, but at most 16 k on the ground so that steep incidence stays affordable.
View sampleSpacing(const SensorConfig& sensor, const SarGeometry& g) {
  const int k = sensor.oversampling;
  const double da = sensor.azimuthSpacingM, dr = sensor.rangeSpacingM, s = g.rangeScale;
  View view;
  view.dx = da / k;
  const double slantSpacing = dr / s, tanT = std::tan(g.theta), cotT = 1.0 / tanT;
  view.dy = slantSpacing / (k * std::max(tanT, cotT));
  view.dy = std::max(view.dy, slantSpacing * cotT / (16.0 * k));
  return view;
}

// The sampling lattice, step 2: the grid (explicit, or the scene's bounds incl. the mirrored
// vertices' foot ranges when `mirrorBounds`) and the view's extent and depth range on it.
SarGrid frameView(const TriangleMesh& mesh, const SensorConfig& sensor, const SarGeometry& g,
                  const PreparedScene& scene, bool mirrorBounds, View& view) {
  const int k = sensor.oversampling;
  const double da = sensor.azimuthSpacingM, dr = sensor.rangeSpacingM, s = g.rangeScale;
  const Vec3& o = scene.origin;
  const double aO = g.azimuth(o), dO = g.slantRange(o);
  // Bounds of the view (relative) and of the grid (absolute), mirrored vertices included.
  double xMin = INFINITY, xMax = -INFINITY, yMin = INFINITY, yMax = -INFINITY, dMin = INFINITY,
         dMax = -INFINITY, rMin = INFINITY, rMax = -INFINITY;
  const std::size_t nv = mesh.vertices.size();
  for (std::size_t i = 0; i < nv; ++i) {
    for (int m = 0; m < (mirrorBounds ? 2 : 1); ++m) {
      Vec3 p{scene.vertices[3 * i], scene.vertices[3 * i + 1], scene.vertices[3 * i + 2]};
      if (m == 1) p[2] = scene.mirroredZ(std::uint32_t(i));
      const double x = g.azimuth(p), y = g.elevation(p), d = g.slantRange(p);
      xMin = std::min(xMin, x), xMax = std::max(xMax, x);
      yMin = std::min(yMin, y), yMax = std::max(yMax, y);
      dMin = std::min(dMin, d), dMax = std::max(dMax, d);
      // Single bounce at d; double bounce at the foot's range.
      const double foot = d + std::cos(g.theta) * (p[2] - scene.groundOf(std::uint32_t(i)));
      const double r1 = s * d, r2 = m == 1 ? s * foot : r1;
      rMin = std::min({rMin, r1, r2}), rMax = std::max({rMax, r1, r2});
    }
  }
  SarGrid grid;
  grid.azimuthSpacingM = da;
  grid.rangeSpacingM = dr;
  if (sensor.rows) {
    grid.rows = *sensor.rows;
    grid.cols = *sensor.cols;
    grid.azimuth0M = *sensor.azimuth0M;
    grid.range0M = *sensor.range0M;
  } else if (nv == 0) {
    grid.rows = grid.cols = 1;
    grid.azimuth0M = grid.range0M = 0;
  } else {
    grid.rows = static_cast<int>(std::min(1e9, std::floor((xMax - xMin) / da) + 1));
    grid.cols = static_cast<int>(std::min(1e9, std::floor((rMax - rMin) / dr) + 1));
    grid.azimuth0M = aO + xMin + 0.5 * da;
    grid.range0M = s * dO + rMin + 0.5 * dr;
  }
  const double cellLimit = 1 << 28;
  if (double(grid.rows) * grid.cols > cellLimit)
    throw Error(concat("simulate: a grid of ", grid.rows, " x ", grid.cols,
                       " cells is larger than the limit of ", cellLimit,
                       " cells; use coarser spacing or an explicit smaller grid"));
  view.xLo = grid.azimuth0M - 0.5 * da - aO;
  view.cols = static_cast<long long>(grid.rows) * k;
  view.rangeEdgeRel = grid.range0M - 0.5 * dr - s * dO;
  if (nv == 0) yMin = yMax = dMin = dMax = 0;
  // The sample lattice follows the grid: in azimuth k samples per cell from the grid's edge
  // (view.xLo above); in elevation, for an explicit grid, whole multiples of dy from e.P = 0 (P
  // in the mesh's coordinates), so two meshes sharing a region, rendered onto grids on one
  // lattice, sample it at the same points (city tiles match the whole run). An automatic grid
  // moves with the mesh, and so does its elevation lattice (from the lowest elevation): the image
  // does not change when the scene is translated.
  const double eO = g.elevation(o);
  view.yLo = sensor.rows ? std::floor((yMin + eO) / view.dy) * view.dy - eO : yMin;
  view.rows = std::max(1LL, static_cast<long long>(std::ceil((yMax - view.yLo) / view.dy)));
  const double depthMargin = 1.0 + 0.01 * (dMax - dMin);
  view.dLo = dMin - depthMargin;
  view.dHi = dMax + depthMargin;
  if (double(view.rows) * double(view.cols) > 1e11)
    throw Error(concat("simulate: the sensor view needs ", view.cols, " x ", view.rows,
                       " samples; lower the oversampling or coarsen the spacing"));
  return grid;
}

// What the scatter of a pass reads and writes: render()'s state of one render.
struct ScatterContext {
  const PreparedScene& scene;
  const View& view;
  SarImage& image;
  Accumulators& acc;
  const std::vector<float>& pointAzimuth;
  std::atomic<std::size_t>& hiddenMirrored;
  int k;
  double da, dr, s, sinT, cosT;
  std::size_t cols;
  long long rows;
  bool subpixel, gapShadow, coherent;
  double phasePerPixel;
  float localDepthSlack;
  double depthSlackM, edgeTolerance;
};

// A sample covers `width` pixels of range around its centre (the facet's range per
// elevation times the sample spacing): its power is split over the cells it overlaps, so
// per-cell values do not jitter with the sample rows. Returns the centre's cell (or
// kOutside); samples within float rounding of the grid's outer edges belong to the edge
// cells. Power falling outside the grid's range extent is added to `outside`.
template <class Add>
std::size_t spreadRange(const ScatterContext& context, double rangeRel, double width, Add&& add,
                        double power, double& outsideSink) {
  const View& view = context.view;
  const double dr = context.dr, da = context.da, edgeTolerance = context.edgeTolerance;
  const std::size_t cols = context.cols;
  const double x = (rangeRel - view.rangeEdgeRel) / dr;
  double centre = std::floor(x);
  if (centre == -1 && x > -edgeTolerance) centre = 0;
  if (centre == double(cols) && x < cols + edgeTolerance) centre = double(cols) - 1;
  const bool inside = centre >= 0 && centre < double(cols);
  if (!(width > 1e-6) || width > 64) {
    if (!inside) {
      outsideSink += power * da * dr;
      return kOutside;
    }
    add(std::size_t(centre), 1.0, x - (centre + 0.5));
    return std::size_t(centre);
  }
  const double lo = x - 0.5 * width, hi = x + 0.5 * width;
  double outside = 1.0;
  for (double c = std::max(0.0, std::floor(lo)); c <= std::min(double(cols) - 1, hi); ++c) {
    const double overlap = std::min(hi, c + 1) - std::max(lo, c);
    if (overlap <= 0) continue;
    // The share's own position: the middle of the overlap, from the cell's centre.
    add(std::size_t(c), overlap / width, 0.5 * (std::max(lo, c) + std::min(hi, c + 1)) - c - 0.5);
    outside -= overlap / width;
  }
  if (outside > 1e-9) outsideSink += outside * power * da * dr;
  return inside ? std::size_t(centre) : kOutside;
}

// Scatter of one pass's samples in view columns [iBegin, iEnd) of a tile, rows of the
// read-back bottom-up = increasing y. Every output cell of these columns belongs to grid rows
// that no other range touches, and each range runs in the serial order: the sums are the
// same bits for any number of threads.
void scatterPass(const ScatterContext& context, int kind, long long tx, int tw, int th, double y0,
                 std::size_t iBegin, std::size_t iEnd) {
  const PreparedScene& scene = context.scene;
  const View& view = context.view;
  SarImage& image = context.image;
  Accumulators& acc = context.acc;
  const std::vector<float>& pointAzimuth = context.pointAzimuth;
  std::atomic<std::size_t>& hiddenMirrored = context.hiddenMirrored;
  const int k = context.k;
  const double dr = context.dr, s = context.s, sinT = context.sinT, cosT = context.cosT;
  const std::size_t cols = context.cols;
  const long long rows = context.rows;
  const bool subpixel = context.subpixel, gapShadow = context.gapShadow,
             coherent = context.coherent;
  const double phasePerPixel = context.phasePerPixel, depthSlackM = context.depthSlackM;
  const float localDepthSlack = context.localDepthSlack;
  auto spread = [&](double rangeRel, double width, auto&& add, double power, double& outsideSink) {
    return spreadRange(context, rangeRel, width, add, power, outsideSink);
  };
  const std::uint32_t* ids = acc.ids[kind].data();
  const float* depths = acc.depths[kind].data();
  const double depthSpan = view.dHi - view.dLo;
  const std::uint32_t* visibleIds = acc.ids[0].data();
  const float* visibleDepths = acc.depths[0].data();
  const bool local = scene.local();
  std::vector<double>& outsideRows = acc.rowOutside[kind];
  // Blocks of whole grid rows, about 64 view columns wide (four cache lines of ids): the
  // samples of a block, taken elevation row by elevation row, write into a few grid rows at
  // a time (a row-major sweep of the whole tile wrote one grid row per sample, a new cache
  // line and page each time). Within a grid row the order of the sums is that of the full
  // sweep (j, then i), so the bits do not change.
  // (64 columns and a software prefetch 8 elevation rows ahead: -20 % scatter CPU against 16
  // columns without prefetch, measured on bench_render --quick.)
  constexpr int kBlockCols = 64, kPrefetch = 8;
  const long long blockRows = std::max(1, kBlockCols / k);
  long long rowOf[64];  // block width <= max(64, k) = 64 columns (k <= 64)
  for (std::size_t b0 = iBegin; b0 < iEnd;) {
    const long long firstRow = (tx + static_cast<long long>(b0)) / k;
    const std::size_t b1 =
        std::min<std::size_t>(iEnd, static_cast<std::size_t>((firstRow + blockRows) * k - tx));
    for (std::size_t i = b0; i < b1; ++i) rowOf[i - b0] = (tx + static_cast<long long>(i)) / k;
    for (int j = 0; j < th; ++j) {
      const double y = y0 + (j + 0.5) * view.dy;
      if (j + kPrefetch < th) {
        for (std::size_t i = b0; i < b1; i += 16) {
          __builtin_prefetch(ids + std::size_t(j + kPrefetch) * std::size_t(tw) + i);
          __builtin_prefetch(depths + std::size_t(j + kPrefetch) * std::size_t(tw) + i);
        }
      }
      for (std::size_t i = b0; i < b1; ++i) {
        const std::size_t at = std::size_t(j) * std::size_t(tw) + i;
        const std::uint32_t id = ids[at];
        if (!id) {
          if (kind == 0 && gapShadow) acc.gapX[std::size_t(tx) + i] = NAN;  // no surface
          continue;
        }
        const long long row = rowOf[i - b0];
        if (row >= rows) continue;
        const std::size_t rowBase = std::size_t(row) * cols;
        double& outside = outsideRows[std::size_t(row)];
        const double d = view.dLo + depthSpan * depths[at];
        if (kind == 0) {
          const std::uint32_t face = scene.visibleFace[id - 1];
          const double power = scene.power[face], dominantShare = scene.dominant[face];
          const double coverage = scene.coverage[face];
          const bool layover = scene.layover[face];
          double azimuthOffset = 0;
          if (subpixel) {
            const float point = pointAzimuth[face];
            azimuthOffset =
                (std::isnan(point) ? (double(tx) + double(i) + 0.5) / k : double(point)) -
                double(row) - 0.5;
          }
          const std::size_t centre = spread(
              s * d, scene.rangeWidth[face],
              [&](std::size_t c, double w, double rangeOffset) {
                image.single[rowBase + c] += float(power * w);
                image.dominant[rowBase + c] += float(power * dominantShare * w);
                image.shadow[rowBase + c] += float(coverage * w);  // visible coverage
                if (layover) image.layover[rowBase + c] += float(coverage * w);
                if (subpixel) {
                  image.azimuthOffset[rowBase + c] += float(power * w * azimuthOffset);
                  image.rangeOffset[rowBase + c] += float(power * w * rangeOffset);
                }
                if (coherent) {
                  const double a = std::sqrt(power * w);
                  const double phase = phasePerPixel * (double(c) + 0.5 + rangeOffset);
                  acc.coherentRe[0][rowBase + c] += float(a * std::cos(phase));
                  acc.coherentIm[0][rowBase + c] += float(a * std::sin(phase));
                  acc.coherentN[0][rowBase + c] += 1.f;
                }
              },
              power, outside);
          if (gapShadow) {
            // A range hole: this sample's footprint begins beyond every earlier one of its
            // azimuth line, by a step from the previous visible sample larger than either
            // footprint (the range a continuous surface spans between the two rays): the
            // surface between maps to the hole but is hidden, the radar shadow.
            const std::size_t column = std::size_t(tx) + i;
            // The footprint as spread() takes it (a point when narrower than 1e-6 or wider
            // than 64 pixels), so that holes are exactly the ranges without visible coverage.
            const double x = (s * d - view.rangeEdgeRel) / dr, rawW = scene.rangeWidth[face];
            const double w = !(rawW > 1e-6) || rawW > 64 ? 0.0 : rawW;
            const double lo = x - 0.5 * w, hi = x + 0.5 * w;
            const double prevX = acc.gapX[column];
            if (!std::isnan(prevX)) {
              const double maxHi = acc.gapHi[column];
              if (lo > maxHi && x - prevX > std::max(w, acc.gapW[column]) * (1 + 1e-3) + 1e-4) {
                const double first = std::max(0.0, std::floor(maxHi));
                const double last = std::min(double(cols) - 1, std::ceil(lo) - 1);
                for (double c = first; c <= last; ++c)
                  if (std::min(lo, c + 1) - std::max(maxHi, c) > 0)
                    acc.occluded[rowBase + std::size_t(c)] = 1;
              }
              acc.gapHi[column] = std::max(maxHi, hi);
            } else {
              acc.gapHi[column] = hi;
            }
            acc.gapX[column] = x;
            acc.gapW[column] = w;
          }
          if (centre == kOutside) continue;
          image.incidence[rowBase + centre] += scene.incidenceDeg[face];
          image.height[rowBase + centre] += static_cast<float>(y * sinT - d * cosT);
          image.count[rowBase + centre] += 1.f;
        } else if (kind == 1) {
          const std::uint32_t face = acc.peelFace[id - 1];
          double none = 0;
          spread(
              s * d, scene.rangeWidth[face],
              [&](std::size_t c, double, double) { acc.occluded[rowBase + c] = 1; }, 0.0, none);
        } else {
          // Only mirrored facets are drawn: the ray met no real facet first when its visible
          // hit is mirror-plane ground (or nothing). Any real facet above the plane lies
          // nearer than every mirrored one, so this is the depth test of real + mirrored.
          const std::uint32_t visible = visibleIds[at];
          if (visible && !scene.isGround[scene.visibleFace[visible - 1]]) continue;
          const std::uint32_t face = acc.mirrorFace[(id & ~kMirroredBit) - 1];
          const double power = scene.doublePower[face];
          if (power <= 0) continue;
          // Mirrored point z' = y sin - d cos; its foot lies at d + cos (z' - z0).
          const double zMirrored = y * sinT - d * cosT;
          double ground = scene.groundZRel;
          if (local) {
            // Local planes: the mirrored point must lie behind the visible ground, and the
            // foot is at the face's ground under the sample.
            if (visible && depths[at] < visibleDepths[at] - localDepthSlack) continue;
            const auto& plane = scene.footPlane[face];
            const double x = view.xLo + (double(tx) + double(i) + 0.5) * view.dx;
            ground = double(plane[0]) * x + double(plane[1]) * y + double(plane[2]);
          }
          // The return leg: the real facet point (z = 2 g - z') must be the surface the
          // visible pass sees at its own sample (within the facet's depth change over one
          // sample); when something nearer hides it, as the back wall from inside, the
          // path cannot return. (Unchecked when that sample lies in another tile.)
          const double dz = 2 * (ground - zMirrored);
          const long long jReal =
              static_cast<long long>(std::floor((y + sinT * dz - y0) / view.dy));
          if (jReal >= 0 && jReal < th) {
            const std::size_t atReal = std::size_t(jReal) * std::size_t(tw) + i;
            if (visibleIds[atReal]) {
              const double dReal = d - cosT * dz;
              const double dSeen = view.dLo + depthSpan * visibleDepths[atReal];
              const double tolerance = scene.rangeWidth[face] * dr / s + depthSlackM;
              if (dSeen < dReal - tolerance) {
                hiddenMirrored.fetch_add(1, std::memory_order_relaxed);
                continue;
              }
            }
          }
          const double foot = d + cosT * (zMirrored - ground);
          double rangeOffset = 0;
          const std::size_t c = spread(
              s * foot, 0.0, [&](std::size_t, double, double inCell) { rangeOffset = inCell; },
              power, outside);
          if (c == kOutside) continue;
          image.doubles[rowBase + c] += float(power);
          if (subpixel) {
            const float point = pointAzimuth[face];
            const double azimuthOffset =
                (std::isnan(point) ? (double(tx) + double(i) + 0.5) / k : double(point)) -
                double(row) - 0.5;
            acc.doubleAzimuth[rowBase + c] += float(power * azimuthOffset);
            acc.doubleRange[rowBase + c] += float(power * rangeOffset);
          }
          image.intensity[rowBase + c] += float(power * scene.dominant[face]);  // dominant of
          acc.countDouble[rowBase + c] += 1.f;                                  // the double
          if (coherent) {
            const double a = std::sqrt(double(power));
            const double phase = phasePerPixel * (double(c) + 0.5 + rangeOffset);
            acc.coherentRe[1][rowBase + c] += float(a * std::cos(phase));
            acc.coherentIm[1][rowBase + c] += float(a * std::sin(phase));
            acc.coherentN[1][rowBase + c] += 1.f;
          }
        }
      }
    }
    b0 = b1;
  }
}

// A traced return placed in the grid: its cell, power, dominant share, sub-pixel offsets and
// fractional range column (for the phase), bounce level.
struct TracedHit {
  std::size_t cell;
  float power, dominant, azimuthOffset, rangeOffset, columnX;
  std::uint8_t level;
};

// One view tile's visible-pass read-back (tile origin tx, size tw x th, y0 its first row's
// elevation edge).
struct TracedTile {
  long long tx;
  int tw, th;
  double y0;
  const std::uint32_t* ids;
  const float* depths;
};

// Traced bounces of one tile (no GL): every visible sample's specular path (bounce_tracer.hpp),
// on `threads` ranges of view columns; range c collects its returns in sample order into
// hits[c] (and the power beyond the grid into outside[c]). Per view column, the first segments
// of its samples are traced together (Embree's coherent stream: one column's rays are nearly
// parallel), then each path on its own; the grouping is by column, so it does not depend on
// the number of threads.
void tracedReturnsOfTile(const detail::BounceTracer& tracer, const SarGeometry& g, const View& view,
                         const SarGrid& grid, const std::vector<float>& tube, int bounces,
                         bool coherent, int threads, const TracedTile& tile,
                         std::vector<std::vector<TracedHit>>& hitsOf,
                         std::vector<double>& outside) {
  for (auto& hits : hitsOf) hits.clear();
  std::fill(outside.begin(), outside.end(), 0.0);
  const double depthSpan = view.dHi - view.dLo, da = grid.azimuthSpacingM, dr = grid.rangeSpacingM,
               s = g.rangeScale;
  const std::size_t cols = std::size_t(grid.cols);
  detail::parallelRanges(
      threads, std::size_t(tile.tw), 1, [&](int chunk, std::size_t b, std::size_t e) {
        auto& hits = hitsOf[std::size_t(chunk)];
        detail::BounceReturn returns[4];
        struct Start {
          Vec3 p;
          double d;
          std::uint32_t entry;
        };
        std::vector<Start> starts;
        std::vector<detail::FirstSegment> segments;
        for (std::size_t i = b; i < e; ++i) {
          const double x = view.xLo + (double(tile.tx) + double(i) + 0.5) * view.dx;
          starts.clear();
          segments.clear();
          for (int j = 0; j < tile.th; ++j) {
            const std::size_t at = std::size_t(j) * std::size_t(tile.tw) + i;
            const std::uint32_t id = tile.ids[at];
            if (!id || !(tube[id - 1] > 0)) continue;
            const double y = tile.y0 + (j + 0.5) * view.dy;
            const double d = view.dLo + depthSpan * tile.depths[at];
            const Vec3 p{x * g.f[0] + y * g.e[0] - d * g.u[0], x * g.f[1] + y * g.e[1] - d * g.u[1],
                         x * g.f[2] + y * g.e[2] - d * g.u[2]};
            detail::FirstSegment segment;
            if (!detail::firstSegment(tracer, g, p, id - 1, &segment)) continue;
            starts.push_back({p, d, id - 1});
            segments.push_back(segment);
          }
          tracer.intersectAll(segments);
          for (std::size_t q0 = 0; q0 < starts.size(); ++q0) {
            const Start& first = starts[q0];
            const int n = detail::followSpecularPath(tracer, g, first.p, first.entry, first.d,
                                                     tube[first.entry], bounces, coherent, returns,
                                                     &segments[q0]);
            for (int q = 0; q < n; ++q) {
              const detail::BounceReturn& r = returns[q];
              const double rowX = (r.azimuth - view.xLo) / da;
              const double colX = (s * r.slantRange - view.rangeEdgeRel) / dr;
              const double row = std::floor(rowX), col = std::floor(colX);
              if (!(row >= 0 && row < double(grid.rows) && col >= 0 && col < double(cols))) {
                outside[std::size_t(chunk)] += r.power * da * dr;
                continue;
              }
              hits.push_back({std::size_t(row) * cols + std::size_t(col), float(r.power),
                              float(r.dominant), float(rowX - row - 0.5), float(colX - col - 0.5),
                              float(colX), std::uint8_t(r.level)});
            }
          }
        }
      });
}

// Adds the traced returns to the layers, range by range in order (the serial order: the same
// bits for any number of threads); returns their number.
std::size_t addTracedHits(const std::vector<std::vector<TracedHit>>& hitsOf, bool coherent,
                          double phasePerPixel, SarImage& image, Accumulators& acc) {
  const bool subpixel = !image.azimuthOffset.empty();
  std::size_t n = 0;
  for (const auto& hits : hitsOf) {
    for (const TracedHit& h : hits) {
      (*image.bounceLayer(h.level))[h.cell] += h.power;
      image.intensity[h.cell] += h.dominant;  // the dominant share, as the mirror's
      acc.countDouble[h.cell] += 1.f;
      if (subpixel) {
        acc.doubleAzimuth[h.cell] += h.power * h.azimuthOffset;
        acc.doubleRange[h.cell] += h.power * h.rangeOffset;
      }
      if (coherent) {
        const double a = std::sqrt(double(h.power)), phase = phasePerPixel * double(h.columnX);
        acc.coherentRe[1][h.cell] += float(a * std::cos(phase));
        acc.coherentIm[1][h.cell] += float(a * std::sin(phase));
        acc.coherentN[1][h.cell] += 1.f;
      }
    }
    n += hits.size();
  }
  return n;
}

// The layers from the sums (per cell: any split of the cells gives the same bits): intensity
// = the bounce levels' sum, the dominant share (the coherent sums' with coherent summation),
// shadow, layover, means of incidence and height, counts, sub-pixel offsets.
void GlSarRenderer::finishLayers(SarImage& image, const SensorConfig& sensor, double originZ,
                                 int threads) {
  const int bounces = sensor.bounces();
  const bool coherent = sensor.summation == "coherent";
  const bool subpixel = !image.azimuthOffset.empty();
  const std::size_t cells = image.grid.cells();
  const float nan = std::numeric_limits<float>::quiet_NaN();
  detail::parallelRanges(threads, cells, 4096, [&](int, std::size_t b, std::size_t e) {
    for (std::size_t c = b; c < e; ++c) {
      image.dominant[c] += image.intensity[c];  // the multi-bounce dominant share
      float sum = image.single[c] + image.doubles[c];
      for (int level = 3; level <= bounces; ++level) sum += (*image.bounceLayer(level))[c];
      image.intensity[c] = sum;
      if (coherent) {
        // The coherent sum of the cell's returns is its deterministic (dominant) part: n equal
        // phases give all of their power, random phases about one return's share (the
        // speckle). Single and multiple bounces are taken apart (|Z|^2 / n of a mixed sum
        // would dilute a corner's in-phase returns with the plates' random ones).
        double coherentPower = 0;
        for (int q = 0; q < 2; ++q) {
          const double re = acc_.coherentRe[q][c], im = acc_.coherentIm[q][c];
          const double n = acc_.coherentN[q][c];
          if (n > 0) coherentPower += (re * re + im * im) / n;
        }
        image.dominant[c] = float(std::min<double>(sum, coherentPower));
      }
      image.shadow[c] = acc_.occluded[c] ? 1.f - std::min(1.f, image.shadow[c]) : 0.f;
      image.layover[c] = std::min(1.f, image.layover[c]);
      const float n = image.count[c];
      image.incidence[c] = n > 0 ? image.incidence[c] / n : nan;
      image.height[c] = n > 0 ? static_cast<float>(originZ + image.height[c] / double(n)) : nan;
      image.count[c] = n + acc_.countDouble[c];
      if (subpixel) {
        const float p = image.intensity[c];
        image.azimuthOffset[c] = p > 0 ? (image.azimuthOffset[c] + acc_.doubleAzimuth[c]) / p : 0.f;
        image.rangeOffset[c] = p > 0 ? (image.rangeOffset[c] + acc_.doubleRange[c]) / p : 0.f;
      }
    }
  });
}

SarImage GlSarRenderer::render(const TriangleMesh& mesh, const SensorConfig& sensor,
                               RenderStats* statsOut) {
  const auto start = Clock::now();
  RenderStats stats;
  stats.renderer = context_.renderer();
  stats.triangles = mesh.faces.size();
  const SarGeometry g(sensor);
  const int k = sensor.oversampling;
  const double da = sensor.azimuthSpacingM, dr = sensor.rangeSpacingM, s = g.rangeScale;

  View view = sampleSpacing(sensor, g);

  const auto p0 = Clock::now();
  const int threads = options_.threads > 0 ? options_.threads
                                           : int(std::max(1u, std::thread::hardware_concurrency()));
  PreparedScene scene = prepare(mesh, sensor, g, view, da * dr, dr, threads);
  stats.prepareS = seconds(p0, Clock::now());
  stats.degenerate = scene.degenerate;
  stats.groundFaces = scene.ground;
  const Vec3& o = scene.origin;
  const BounceMethod method = chooseBounceMethod(mesh, sensor, g, scene, threads, stats);

  // (The mirrored vertices bound the view whatever the bounce method, so that the single
  // bounce is sampled alike by every method.)
  const bool mirrorBounds = sensor.bounces() >= 2 && !scene.doubleFace.empty();
  const bool mirror = mirrorBounds && method == BounceMethod::Mirror;
  const bool traced = method == BounceMethod::Traced && !scene.visibleFace.empty();
  const SarGrid grid = frameView(mesh, sensor, g, scene, mirrorBounds, view);
  const std::size_t nv = mesh.vertices.size();
  stats.viewCols = view.cols;
  stats.viewRows = view.rows;

  SarImage image;
  image.grid = grid;
  const std::size_t cells = grid.cells();
  const bool subpixel = sensor.psf && sensor.psfPosition == "subpixel";
  const bool peelShadow = sensor.shadow && sensor.shadowMethod == "peel";
  const bool gapShadow = sensor.shadow && !peelShadow;
  const bool coherent = sensor.summation == "coherent";
  // Two-way phase 4 pi r / lambda per pixel of range (r in slant metres from the grid's edge).
  const double phasePerPixel = 4 * M_PI * (dr / s) / sensor.wavelengthM;
  if (gapShadow) {
    const double none = std::numeric_limits<double>::quiet_NaN();
    for (auto* v : {&acc_.gapX, &acc_.gapW, &acc_.gapHi}) v->assign(std::size_t(view.cols), none);
  }
  // Point-like triangles (narrower in azimuth than one sample): their azimuth, in grid rows from
  // the grid's edge, is their centroid's; NaN for the others (their samples' azimuth lines).
  std::vector<float> pointAzimuth;
  if (subpixel) {
    pointAzimuth.assign(mesh.faces.size(), std::numeric_limits<float>::quiet_NaN());
    detail::parallelRanges(threads, mesh.faces.size(), 4096,
                           [&](int, std::size_t b, std::size_t e) {
                             for (std::size_t fi = b; fi < e; ++fi) {
                               double lo = INFINITY, hi = -INFINITY, sum = 0;
                               for (std::uint32_t v : mesh.faces[fi]) {
                                 if (v >= nv) break;  // prepare() has refused such a mesh already
                                 const Vec3 p{scene.vertices[3 * v], scene.vertices[3 * v + 1],
                                              scene.vertices[3 * v + 2]};
                                 const double x = g.azimuth(p);
                                 lo = std::min(lo, x), hi = std::max(hi, x), sum += x;
                               }
                               if (hi - lo < view.dx)
                                 pointAzimuth[fi] = float((sum / 3 - view.xLo) / da);
                             }
                           });
  }
  {
    // The layers double as accumulators (zeroed; fresh memory for the caller, faulted in by
    // all threads at once), plus two per-cell buffers the renderer keeps between renders.
    const auto a0 = Clock::now();
    std::vector<std::vector<float>*> layers = {
        &image.intensity, &image.single,    &image.doubles, &image.dominant, &image.shadow,
        &image.layover,   &image.incidence, &image.height,  &image.count,    &acc_.countDouble};
    for (int level = 3; level <= sensor.bounces(); ++level)
      layers.push_back(image.bounceLayer(level));
    if (coherent)
      for (int q = 0; q < 2; ++q)
        for (auto* v : {&acc_.coherentRe[q], &acc_.coherentIm[q], &acc_.coherentN[q]})
          layers.push_back(v);
    detail::parallelRanges(threads, layers.size(), 1, [&](int, std::size_t b, std::size_t e) {
      for (std::size_t i = b; i < e; ++i) {
        if (layers[i] == &acc_.countDouble && acc_.countDouble.size() == cells)
          std::fill(acc_.countDouble.begin(), acc_.countDouble.end(), 0.f);
        else
          detail::assignFresh(*layers[i], cells, 0.f);
      }
    });
    if (acc_.occluded.size() == cells)
      std::fill(acc_.occluded.begin(), acc_.occluded.end(), std::uint8_t(0));
    else
      detail::assignFresh(acc_.occluded, cells, std::uint8_t(0));
    for (auto& r : acc_.rowOutside) r.assign(std::size_t(grid.rows), 0.0);
    if (subpixel) {
      for (auto* layer : {&image.azimuthOffset, &image.rangeOffset})
        detail::assignFresh(*layer, cells, 0.f);
      for (auto* layer : {&acc_.doubleAzimuth, &acc_.doubleRange}) {
        if (layer->size() == cells)
          std::fill(layer->begin(), layer->end(), 0.f);
        else
          detail::assignFresh(*layer, cells, 0.f);
      }
    }
    stats.prepareS += seconds(a0, Clock::now());
  }

  const auto& gl = context_.gl();
  context_.makeCurrent();
  const int tile = std::max(1, std::min(options_.maxTileSize, context_.maxTextureSize()));
  const int targetW = static_cast<int>(std::min<long long>(tile, std::max(1LL, view.cols)));
  // Tiles as tall as the texture limit allows within a budget of samples (every tile draws the
  // whole mesh again, so fewer tiles save geometry work; the budget bounds the render targets).
  const long long tallest = std::max<long long>(1, options_.maxTileSamples / targetW);
  const int targetH = static_cast<int>(std::min<long long>(
      std::min<long long>(
          tallest, std::max(1, std::min(options_.maxTileSize * 4, context_.maxTextureSize()))),
      std::max(1LL, view.rows)));

  // Upload.
  auto t0 = Clock::now();
  ensureTargets(targetW, targetH);
  GLuint vao = 0, buffers[4] = {0, 0, 0, 0};
  gl.GenVertexArrays(1, &vao);
  gl.BindVertexArray(vao);
  gl.GenBuffers(4, buffers);
  gl.BindBuffer(GL_ARRAY_BUFFER, buffers[0]);
  gl.BufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(scene.vertices.size() * sizeof(float)),
                scene.vertices.data(), GL_STATIC_DRAW);
  gl.EnableVertexAttribArray(0);
  gl.VertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, 0, nullptr);
  GLuint groundBuffer = 0;
  if (scene.local()) {  // attribute 1 stays disabled (a constant, unused) without local ground
    gl.GenBuffers(1, &groundBuffer);
    gl.BindBuffer(GL_ARRAY_BUFFER, groundBuffer);
    gl.BufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(scene.groundZ2.size() * sizeof(float)),
                  scene.groundZ2.data(), GL_STATIC_DRAW);
    gl.EnableVertexAttribArray(1);
    gl.VertexAttribPointer(1, 1, GL_FLOAT, GL_FALSE, 0, nullptr);
  }
  const std::vector<std::uint32_t> emptyList;
  const std::vector<std::uint32_t>* indexLists[3] = {&scene.visibleIdx, &emptyList,
                                                     &scene.doubleIdx};
  for (int i = 0; i < 3; ++i) {
    gl.BindBuffer(GL_ELEMENT_ARRAY_BUFFER, buffers[1 + i]);
    gl.BufferData(GL_ELEMENT_ARRAY_BUFFER,
                  static_cast<GLsizeiptr>(indexLists[i]->size() * sizeof(std::uint32_t)),
                  indexLists[i]->data(), GL_STATIC_DRAW);
  }
  gl.Finish();
  checkGl("upload");
  stats.uploadS = seconds(t0, Clock::now());

  gl.UseProgram(program_);
  const GLint uClip = gl.GetUniformLocation(program_, "clipFromScene");
  const GLint uMirrorZ2 = gl.GetUniformLocation(program_, "mirrorZ2");
  const GLint uLocalGround = gl.GetUniformLocation(program_, "localGround");
  const GLint uPeelEps = gl.GetUniformLocation(program_, "peelEpsilon");
  gl.Uniform1f(uMirrorZ2, float(2 * scene.groundZRel));
  gl.Uniform1i(uLocalGround, scene.local() ? 1 : 0);
  gl.Uniform1f(uPeelEps, float((1e-3 + 1e-5 * (view.dHi - view.dLo)) / (view.dHi - view.dLo)));
  gl.Enable(GL_DEPTH_TEST);
  gl.DepthFunc(GL_LESS);
  gl.DepthMask(GL_TRUE);
  gl.Disable(GL_CULL_FACE);

  // Tiles of the sensor view: the orthographic projection x = f.p, y = e.p, depth = -u.p of
  // each tile's sub-rectangle.
  auto forEachTile = [&](auto&& body) {
    for (long long ty = 0; ty < view.rows; ty += targetH)
      for (long long tx = 0; tx < view.cols; tx += targetW) {
        const int tw = static_cast<int>(std::min<long long>(targetW, view.cols - tx));
        const int th = static_cast<int>(std::min<long long>(targetH, view.rows - ty));
        const double x0 = view.xLo + tx * view.dx, x1 = x0 + tw * view.dx;
        const double y0 = view.yLo + ty * view.dy, y1 = y0 + th * view.dy;
        const double ax = 2 / (x1 - x0), ay = 2 / (y1 - y0), az = 2 / (view.dHi - view.dLo);
        const float clip[16] = {
            float(ax * g.f[0]),  float(ay * g.e[0]),  float(-az * g.u[0]),       0.f,
            float(ax * g.f[1]),  float(ay * g.e[1]),  float(-az * g.u[1]),       0.f,
            float(ax * g.f[2]),  float(ay * g.e[2]),  float(-az * g.u[2]),       0.f,
            float(-ax * x0 - 1), float(-ay * y0 - 1), float(-az * view.dLo - 1), 1.f};
        gl.UniformMatrix4fv(uClip, 1, GL_FALSE, clip);
        gl.Viewport(0, 0, tw, th);
        body(tx, ty, tw, th, y0);
      }
  };

  // Count sweep: samples per visible-list triangle, on a worker thread while the GL thread
  // uploads and draws the visible pass; the powers per sample are needed only by the scatter.
  // Mirrored faces are counted only when a tile's cull keeps them (most are dropped by every
  // tile and need no count), see normalizeDouble.
  const std::size_t nVisible = scene.visibleFace.size(),
                    nDouble = mirror ? scene.doubleFace.size() : 0;
  std::vector<std::uint32_t> counts(nVisible, 0);
  auto countAll = [&] {
    for (std::size_t i = 0; i < nVisible; ++i)
      counts[i] = countSamples(scene, mesh.faces[scene.visibleFace[i]], g, view, false);
  };
  detail::Background countJob(threads > 1, countAll);
  // The rasterised count divides a triangle's power among its samples, except where an
  // explicit grid crops the triangle in azimuth: the view then lacks some of its samples, and
  // the expected count (seen area / sample area) is used.
  const double sampleArea = view.dx * view.dy, viewXHi = view.xLo + double(view.cols) * view.dx;
  auto cropped = [&](std::uint32_t face) {
    double lo = INFINITY, hi = -INFINITY;
    for (std::uint32_t v : mesh.faces[face]) {
      const Vec3 p{scene.vertices[3 * v], scene.vertices[3 * v + 1], scene.vertices[3 * v + 2]};
      lo = std::min(lo, g.azimuth(p)), hi = std::max(hi, g.azimuth(p));
    }
    return lo < view.xLo || hi > viewXHi;
  };
  // Per visible entry: a sample's share of the sensor's beam (the triangle's projected area per
  // sample / cell area), the tube a traced path starts with.
  std::vector<float> tube(traced ? nVisible : 0, 0.f);
  bool normalized = false;
  auto normalize = [&] {
    if (normalized) return;
    normalized = true;
    const auto c0 = Clock::now();
    countJob.join();
    for (std::size_t i = 0; i < nVisible; ++i) {
      const std::uint32_t face = scene.visibleFace[i];
      const double n = cropped(face) ? scene.projectedArea[i] / sampleArea : counts[i];
      if (n == 0) stats.energyUnsampled += scene.power[face] * da * dr;
      scene.power[face] = n > 0 ? float(scene.power[face] / n) : 0.f;
      if (traced && n > 0) tube[i] = float(scene.projectedArea[i] / n / (da * dr));
    }
    stats.countS += seconds(c0, Clock::now());
  };
  // A mirrored face's power per sample, computed once, when a tile first keeps the face (on the
  // cull's worker ranges: each entry is written by one range). Faces never kept get only an
  // "any sample?" test at the end, for energy_unsampled, which sums in the entry order.
  std::vector<std::uint8_t> doubleDone(nDouble, 0);
  std::vector<double> doubleUnsampled(nDouble, 0.0);
  auto normalizeDouble = [&](std::size_t q) {
    if (doubleDone[q]) return;
    doubleDone[q] = 1;
    const std::uint32_t face = scene.doubleFace[q];
    const double n = cropped(face) ? scene.projectedMirrorArea[q] / sampleArea
                                   : double(countSamples(scene, mesh.faces[face], g, view, true));
    if (n == 0) doubleUnsampled[q] = scene.doublePower[face] * da * dr;
    scene.doublePower[face] = n > 0 ? float(scene.doublePower[face] / n) : 0.f;
  };

  const double cosT = std::cos(g.theta), sinT = std::sin(g.theta);
  const std::size_t cols = static_cast<std::size_t>(grid.cols);
  const long long rows = grid.rows;
  const std::size_t tileSamples = std::size_t(targetW) * targetH;
  for (int p = 0; p < 3; ++p) {
    if ((p == 1 && !peelShadow) || (p == 2 && !mirror)) continue;  // passes not drawn
    if (acc_.ids[p].size() != tileSamples) {
      detail::assignFresh(acc_.ids[p], tileSamples, 0u);
      detail::assignFresh(acc_.depths[p], tileSamples, 0.f);
    }
  }
  const double edgeTolerance =
      1e-5 + 4e-7 * s * std::max(std::abs(view.dLo), std::abs(view.dHi)) / dr;

  // Window-depth slack of the local-ground test (a mirrored point at the ground itself, as the
  // foot of a wall, must not be lost to float rounding of the two passes' depths).
  const float localDepthSlack =
      float((1e-3 + 1e-5 * (view.dHi - view.dLo)) / (view.dHi - view.dLo));
  const double depthSlackM = 1e-3 + 1e-5 * (view.dHi - view.dLo);  // the same in metres
  std::atomic<std::size_t> hiddenMirrored{0};
  const ScatterContext scatterContext{scene,
                                      view,
                                      image,
                                      acc_,
                                      pointAzimuth,
                                      hiddenMirrored,
                                      k,
                                      da,
                                      dr,
                                      s,
                                      sinT,
                                      cosT,
                                      cols,
                                      rows,
                                      subpixel,
                                      gapShadow,
                                      coherent,
                                      phasePerPixel,
                                      localDepthSlack,
                                      depthSlackM,
                                      edgeTolerance};
  auto scatter = [&](int kind, long long tx, int tw, int th, double y0, std::size_t iBegin,
                     std::size_t iEnd) {
    scatterPass(scatterContext, kind, tx, tw, th, y0, iBegin, iEnd);
  };
  // One pass's scatter split over grid rows into `threads` ranges.
  auto scatterAll = [&](int kind, long long tx, int tw, int th, double y0) {
    const long long rowFirst = tx / k, rowEnd = (tx + tw - 1) / k + 1;
    detail::parallelRanges(
        threads, std::size_t(rowEnd - rowFirst), 1, [&](int, std::size_t b, std::size_t e) {
          const long long i0 = std::max(0LL, (rowFirst + (long long)b) * k - tx);
          const long long i1 = std::min<long long>(tw, (rowFirst + (long long)e) * k - tx);
          if (i1 > i0) scatter(kind, tx, tw, th, y0, std::size_t(i0), std::size_t(i1));
        });
  };

  // Whether any sample within one sample of a mirrored face's footprint in the tile sees
  // mirror-plane ground or nothing (conservative: the rasteriser's edge rule cannot reach
  // further). Rows: the face's x extent within the band [j - 1, j + 1], widened by one sample.
  auto mirrorMayCount = [&](const std::array<std::uint32_t, 3>& face, long long tx, long long ty,
                            int tw, int th) -> std::uint8_t {
    double x[3], y[3];
    for (int c = 0; c < 3; ++c) {
      const std::uint32_t v = face[c];
      const Vec3 p{scene.vertices[3 * v], scene.vertices[3 * v + 1], scene.mirroredZ(v)};
      x[c] = (g.azimuth(p) - view.xLo) / view.dx - 0.5 - double(tx);  // tile sample i at x = i
      y[c] = (g.elevation(p) - view.yLo) / view.dy - 0.5 - double(ty);
    }
    const double yLo = std::min({y[0], y[1], y[2]}), yHi = std::max({y[0], y[1], y[2]});
    const double xLo = std::min({x[0], x[1], x[2]}), xHi = std::max({x[0], x[1], x[2]});
    if (yHi + 1 < 0 || yLo - 1 > th - 1 || xHi + 1 < 0 || xLo - 1 > tw - 1) return 0;
    const std::size_t stride = std::size_t(tw) + 1;
    const int j0 = int(std::max(0.0, std::floor(yLo) - 1));
    const int j1 = int(std::min(double(th - 1), std::ceil(yHi) + 1));
    {
      // Every sample the rows below test lies in columns [floor(xLo) - 1, ceil(xHi) + 1] of
      // rows [j0, j1]: no ground/empty sample in the 16 x 16 blocks covering them, no count.
      const int bi0 = int(std::max(0.0, std::floor(xLo) - 1)) / kOpenBlock;
      const int bi1 = int(std::min(double(tw - 1), std::ceil(xHi) + 1)) / kOpenBlock;
      const std::size_t blockCols = std::size_t(tw + kOpenBlock - 1) / kOpenBlock;
      bool open = false;
      for (int bj = j0 / kOpenBlock; bj <= j1 / kOpenBlock && !open; ++bj)
        for (int bi = bi0; bi <= bi1 && !open; ++bi)
          open = acc_.openBlocks[std::size_t(bj) * blockCols + std::size_t(bi)] != 0;
      if (!open) return 0;
    }
    for (int j = j0; j <= j1; ++j) {
      const double bandLo = j - 1, bandHi = j + 1;
      double lo = INFINITY, hi = -INFINITY;
      for (int a = 0; a < 3; ++a) {
        const int b = (a + 1) % 3;
        const double ya = y[a], yb = y[b];
        double ta = 0, tb = 1;
        if (ya == yb) {
          if (ya < bandLo || ya > bandHi) continue;
        } else {
          const double u0 = (bandLo - ya) / (yb - ya), u1 = (bandHi - ya) / (yb - ya);
          ta = std::max(0.0, std::min(u0, u1)), tb = std::min(1.0, std::max(u0, u1));
          if (ta > tb) continue;
        }
        for (double tt : {ta, tb}) {
          const double xe = x[a] + tt * (x[b] - x[a]);
          lo = std::min(lo, xe), hi = std::max(hi, xe);
        }
      }
      if (!(hi >= lo)) continue;
      const double first = std::max(0.0, std::floor(lo) - 1);
      const double last = std::min(double(tw - 1), std::ceil(hi) + 1);
      if (first > last) continue;  // this row's span lies beside the tile
      const int i0 = int(first), i1 = int(last);
      const std::uint16_t* row = acc_.openPrefix.data() + std::size_t(j) * stride;
      if (row[i1 + 1] != row[i0]) return 1;
    }
    return 0;
  };

  // Traced bounces (tracedReturnsOfTile, addTracedHits): per tile, after its visible pass.
  std::vector<std::vector<TracedHit>> tracedHits(std::size_t(std::max(1, threads)));
  std::vector<double> tracedOutsideOf(tracedHits.size(), 0.0);
  double tracedOutside = 0;
  const int bounces = sensor.bounces();
  auto traceTile = [&](long long tx, int tw, int th, double y0) {
    const TracedTile readBack{tx, tw, th, y0, acc_.ids[0].data(), acc_.depths[0].data()};
    tracedReturnsOfTile(*tracer_, g, view, grid, tube, bounces, coherent, threads, readBack,
                        tracedHits, tracedOutsideOf);
    stats.tracedReturns += addTracedHits(tracedHits, coherent, phasePerPixel, image, acc_);
    for (double v : tracedOutsideOf) tracedOutside += v;
  };

  forEachTile([&](long long tx, long long ty, int tw, int th, double y0) {
    ++stats.tiles;

    if (scene.visibleFace.empty()) return;
    // The scatter of a pass runs on worker threads while the GL thread draws the next one
    // (each pass writes its own layers; the double bounce reads the visible ids, read-only).
    drawPass(Pass::Visible, buffers[1], scene.visibleIdx.size(), tw, th, stats);
    normalize();
    detail::Background visibleJob(threads > 1, [&] { scatterAll(0, tx, tw, th, y0); });
    // The double-bounce pass draws only the mirrored faces that can give one: a mirrored face
    // counts only at samples whose visible hit is mirror-plane ground or nothing (scatter kind
    // 2), and it hides only other mirrored faces at its own samples; a face with no such sample
    // within a sample's distance of its footprint changes nothing and is dropped. Runs on a
    // worker while the GL thread draws the shadow pass.
    auto cullMirrored = [&] {
      // Per tile row, prefix counts (mod 2^16: a span is at most 16385 samples) of the samples
      // whose visible hit is ground or nothing: any span is then two reads.
      const std::size_t stride = std::size_t(tw) + 1;
      if (acc_.openPrefix.size() < stride * std::size_t(th))
        detail::assignFresh(acc_.openPrefix, stride * std::size_t(th), std::uint16_t(0));
      detail::parallelRanges(threads, std::size_t(th), 1, [&](int, std::size_t b, std::size_t e) {
        for (std::size_t j = b; j < e; ++j) {
          const std::uint32_t* ids = acc_.ids[0].data() + j * std::size_t(tw);
          std::uint16_t* row = acc_.openPrefix.data() + j * stride;
          std::uint16_t sum = 0;
          row[0] = 0;
          for (int i = 0; i < tw; ++i) {
            const std::uint32_t v = ids[i];
            sum = std::uint16_t(sum + (!v || scene.isGround[scene.visibleFace[v - 1]]));
            row[i + 1] = sum;
          }
        }
      });
      const std::size_t blockCols = std::size_t(tw + kOpenBlock - 1) / kOpenBlock,
                        blockRows = std::size_t(th + kOpenBlock - 1) / kOpenBlock;
      acc_.openBlocks.assign(blockCols * blockRows, 0);
      detail::parallelRanges(threads, blockRows, 1, [&](int, std::size_t b, std::size_t e) {
        for (std::size_t bj = b; bj < e; ++bj)
          for (std::size_t j = bj * kOpenBlock;
               j < std::min(std::size_t(th), (bj + 1) * kOpenBlock); ++j) {
            const std::uint16_t* row = acc_.openPrefix.data() + j * stride;
            for (std::size_t bi = 0; bi < blockCols; ++bi) {
              const std::size_t i0 = bi * kOpenBlock,
                                i1 = std::min(std::size_t(tw), i0 + kOpenBlock);
              if (row[i1] != row[i0]) acc_.openBlocks[bj * blockCols + bi] = 1;
            }
          }
      });
      acc_.mirrorKeep.assign(scene.doubleFace.size(), 0);
      detail::parallelRanges(
          threads, scene.doubleFace.size(), 1024, [&](int, std::size_t b, std::size_t e) {
            for (std::size_t q = b; q < e; ++q) {
              acc_.mirrorKeep[q] = mirrorMayCount(mesh.faces[scene.doubleFace[q]], tx, ty, tw, th);
              if (acc_.mirrorKeep[q] || !options_.cull) normalizeDouble(q);
            }
          });
    };
    // The faces of a pass that `keep(q)` keeps (primitive -> face, and their 3 indices each),
    // uploaded as that pass's index buffer.
    auto uploadKept = [&](const std::vector<std::uint32_t>& faces,
                          const std::vector<std::uint32_t>& idx,
                          std::vector<std::uint32_t>& keptFace, std::vector<std::uint32_t>& keptIdx,
                          GLuint buffer, auto&& keep) {
      keptFace.clear();
      keptIdx.clear();
      for (std::size_t q = 0; q < faces.size(); ++q) {
        if (!keep(q)) continue;
        keptFace.push_back(faces[q]);
        keptIdx.insert(keptIdx.end(), idx.begin() + 3 * std::ptrdiff_t(q),
                       idx.begin() + 3 * std::ptrdiff_t(q + 1));
      }
      gl.BindBuffer(GL_ELEMENT_ARRAY_BUFFER, buffer);
      gl.BufferData(GL_ELEMENT_ARRAY_BUFFER,
                    static_cast<GLsizeiptr>(keptIdx.size() * sizeof(std::uint32_t)), keptIdx.data(),
                    GL_STREAM_DRAW);
    };
    std::optional<detail::Background> cullJob;
    if (mirror) cullJob.emplace(threads > 1, cullMirrored);
    std::optional<detail::Background> peelJob;
    if (peelShadow && !scene.frontFace.empty()) {
      // The shadow pass draws only the front faces hidden somewhere: a face visible at all its
      // samples is discarded by the peel test at each of them (same geometry, same depths), so
      // dropping it changes nothing. Visible samples per face come from the visible pass.
      const auto q0 = Clock::now();
      acc_.seen.assign(nVisible, 0);
      const std::uint32_t* visibleIds = acc_.ids[0].data();
      const std::size_t n = std::size_t(tw) * std::size_t(th);
      for (std::size_t i = 0; i < n; ++i)
        if (visibleIds[i]) ++acc_.seen[visibleIds[i] - 1];
      uploadKept(scene.frontFace, scene.frontIdx, acc_.peelFace, acc_.peelIdx, buffers[2],
                 [&](std::size_t q) {
                   const std::uint32_t vi = scene.frontVisible[q];
                   return !(options_.cull && counts[vi] > 0 && acc_.seen[vi] == counts[vi]);
                 });
      stats.cullS += seconds(q0, Clock::now());
      stats.shadowTriangles += acc_.peelFace.size();
      drawPass(Pass::Shadow, buffers[2], acc_.peelIdx.size(), tw, th, stats);
      peelJob.emplace(threads > 1, [&] { scatterAll(1, tx, tw, th, y0); });
    }
    if (mirror) {
      const auto q0 = Clock::now();
      cullJob->join();
      uploadKept(scene.doubleFace, scene.doubleIdx, acc_.mirrorFace, acc_.mirrorIdx, buffers[3],
                 [&](std::size_t q) { return !options_.cull || acc_.mirrorKeep[q] != 0; });
      stats.cullS += seconds(q0, Clock::now());
      stats.mirrorTriangles += acc_.mirrorFace.size();
      drawPass(Pass::Mirrored, buffers[3], acc_.mirrorIdx.size(), tw, th, stats);
    }
    const auto c0 = Clock::now();
    if (mirror) scatterAll(2, tx, tw, th, y0);
    if (traced) {
      const auto trace0 = Clock::now();
      traceTile(tx, tw, th, y0);
      const double traceSeconds = seconds(trace0, Clock::now());
      stats.traceS += traceSeconds;
      stats.scatterS -= traceSeconds;  // the scatter column without the tracing
    }
    visibleJob.join();
    if (peelJob) peelJob->join();
    stats.scatterS += seconds(c0, Clock::now());
  });
  normalize();  // joins the count thread when nothing was drawn
  for (std::size_t q = 0; q < nDouble; ++q) {
    if (!doubleDone[q]) {
      const std::uint32_t face = scene.doubleFace[q];
      const bool none = cropped(face)
                            ? !(scene.projectedMirrorArea[q] / sampleArea != 0)
                            : countSamples(scene, mesh.faces[face], g, view, true, true) == 0;
      if (none) doubleUnsampled[q] = scene.doublePower[face] * da * dr;
    }
    stats.energyUnsampled += doubleUnsampled[q];
  }
  gl.BindFramebuffer(GL_FRAMEBUFFER, 0);
  gl.DeleteBuffers(4, buffers);
  if (groundBuffer) {
    gl.DeleteBuffers(1, &groundBuffer);
    gl.BindVertexArray(0);
  }
  gl.DeleteVertexArrays(1, &vao);

  // Layers from the sums (per cell: any split of the cells gives the same bits).
  const auto l0 = Clock::now();
  finishLayers(image, sensor, o[2], threads);
  for (const auto& perRow : acc_.rowOutside)
    for (double v : perRow) stats.energyOutsideGrid += v;
  stats.energyOutsideGrid += tracedOutside;
  stats.mirrorHiddenSamples = hiddenMirrored.load();
  stats.energyPerBounce.clear();
  for (int level = 1; level <= bounces; ++level) {
    double sum = 0;
    for (float v : *image.bounceLayer(level)) sum += v;
    stats.energyPerBounce.push_back(sum * da * dr);
  }
  stats.scatterS += seconds(l0, Clock::now());
  stats.totalS = seconds(start, Clock::now());
  if (statsOut) *statsOut = stats;
  return image;
}

}  // namespace

std::unique_ptr<SarRenderer> makeGlSarRenderer(const GlRendererOptions& options) {
  return std::make_unique<GlSarRenderer>(options);
}

std::vector<std::string> listEglDevices() { return gl::listDevices(); }

}  // namespace lisar
