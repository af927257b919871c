// Tests for render/renderer.h: analytic checks of projection, orientation, colours and the
// mesh cache, then image regression of two small scenes against tests/reference/*.png.
//
// Regenerate the references (only when a change of the pictures is intended):
//   TERRACUT_UPDATE_REFERENCES=1 ctest --test-dir BUILD_DIR -R 'render regression'
// Failures write <name>.candidate.png and <name>.diff.png into render_failures/ under the
// working directory (the build directory under ctest) and print their paths.
#include <doctest/doctest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <numbers>
#include <string>

#include "core/error.h"
#include "levelset/tool_shape.h"
#include "render/frame_scene.h"
#include "render/icosphere.h"
#include "render/image.h"
#include "render/reference_check.h"
#include "render/renderer.h"

using namespace terracut;
using Eigen::Vector3f;

namespace {

constexpr int kW = 320, kH = 180;  // reference image size [px]

/// Heightfield z = h(x, y) over [x0, x0+sx] x [y0, y0+sy] at spacing dx, two triangles a
/// cell, counter-clockwise seen from above, normals from central differences of h.
TriangleMesh heightfield(float x0, float y0, float sx, float sy, float dx,
                         const std::function<float(float, float)>& h) {
  const int nx = static_cast<int>(std::lround(sx / dx)), ny = static_cast<int>(std::lround(sy / dx));
  TriangleMesh m;
  for (int j = 0; j <= ny; ++j)
    for (int i = 0; i <= nx; ++i) {
      const float x = x0 + i * dx, y = y0 + j * dx, e = 0.5f * dx;
      m.positions.emplace_back(x, y, h(x, y));
      const float hx = (h(x + e, y) - h(x - e, y)) / (2 * e);
      const float hy = (h(x, y + e) - h(x, y - e)) / (2 * e);
      m.normals.push_back(Vector3f(-hx, -hy, 1.0f).normalized());
    }
  auto id = [&](int i, int j) { return static_cast<uint32_t>(j * (nx + 1) + i); };
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i)
      m.indices.insert(m.indices.end(), {id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j),
                                         id(i + 1, j + 1), id(i, j + 1)});
  return m;
}

float smoothstep(float a, float b, float x) {
  const float t = std::clamp((x - a) / (b - a), 0.0f, 1.0f);
  return t * t * (3 - 2 * t);
}

/// A box tool, to exercise toolMesh() through the ToolShape interface.
class TestBox : public ToolShape {
 public:
  TestBox(Vec3 lo, Vec3 hi) : lo_(lo), hi_(hi) {}
  double sdf(const Vec3&, Vec3*) const override { return 0.0; }
  Aabb localBounds() const override { Aabb b; b.extend(lo_); b.extend(hi_); return b; }
  void triangles(std::vector<Vec3>& v, std::vector<int>& idx) const override {
    v.clear();
    for (int c = 0; c < 8; ++c)
      v.emplace_back((c & 1) ? hi_.x() : lo_.x(), (c & 2) ? hi_.y() : lo_.y(),
                     (c & 4) ? hi_.z() : lo_.z());
    idx = {0, 2, 1, 1, 2, 3, 4, 5, 6, 5, 7, 6, 0, 1, 4, 1, 5, 4,
           2, 6, 3, 3, 6, 7, 0, 4, 2, 2, 4, 6, 1, 3, 5, 3, 7, 5};
  }

 private:
  Vec3 lo_, hi_;
};

/// Blade frame of docs/model.md section 10: local x = width axis, z = front normal, y = z x x.
Eigen::Matrix4f bladeModel(const Vector3f& edge, const Vector3f& normal, const Vector3f& width) {
  const Vector3f z = normal.normalized();
  const Vector3f x = (width - width.dot(z) * z).normalized();
  const Vector3f y = z.cross(x);
  Eigen::Matrix4f m = Eigen::Matrix4f::Identity();
  m.block<3, 1>(0, 0) = x;
  m.block<3, 1>(0, 1) = y;
  m.block<3, 1>(0, 2) = z;
  m.block<3, 1>(0, 3) = edge;
  return m;
}

/// Deterministic pseudo-random numbers in [0, 1) (fixed seed, no std:: distributions,
/// whose output differs between standard libraries).
struct Lcg {
  uint64_t s = 12345;
  float next() {
    s = s * 6364136223846793005ULL + 1442695040888963407ULL;
    return static_cast<float>((s >> 40) & 0xFFFFFF) / 16777216.0f;
  }
};

/// Scene 1: soil with a trench along x and a dome beside it.
struct TrenchScene {
  TriangleMesh soil = heightfield(-3.0f, -2.0f, 6.0f, 4.0f, 0.05f, [](float x, float y) {
    const float trench = -0.5f * (1.0f - smoothstep(0.5f, 1.0f, std::abs(y))) *
                         smoothstep(-2.5f, -1.5f, x) * (1.0f - smoothstep(1.5f, 2.5f, x));
    const float r2 = (x - 1.6f) * (x - 1.6f) + (y - 1.3f) * (y - 1.3f);
    const float dome = r2 < 0.81f ? 0.45f * (1.0f - r2 / 0.81f) : 0.0f;
    return trench + dome;
  });
  FrameScene frame() const {
    FrameScene f;
    f.camera.eye = Vector3f(-3.2f, -4.6f, 3.0f);
    f.camera.target = Vector3f(0.3f, 0.0f, -0.3f);
    f.camera.fov_deg = 45.0f;
    f.meshes.push_back({&soil, kSoilColour, Eigen::Matrix4f::Identity(), DrawKind::Soil, 1, 0});
    return f;
  }
};

/// Scene 2 (paper Figure 3 in small): a trench cut by a 60 deg blade, a pile of particles in
/// front of it and white slope lines from the blade edge to the surface.
struct BladeScene {
  static float height(float x, float y) {
    const float inside = 1.0f - smoothstep(1.25f, 1.45f, std::abs(y));
    const float cut = -0.4f * (1.0f - smoothstep(-0.3f, 0.1f, x));
    const float bump = 0.12f * smoothstep(-0.3f, 0.2f, x) * (1.0f - smoothstep(0.3f, 1.1f, x));
    return inside * (cut + bump);
  }
  TriangleMesh soil = heightfield(-2.5f, -2.0f, 5.0f, 4.0f, 0.05f, height);
  TriangleMesh blade = toolMesh(TestBox(Vec3(-1.25, 0, -0.05), Vec3(1.25, 1.2, 0)));
  Eigen::Matrix4f blade_model = bladeModel(Vector3f(-0.1f, 0, -0.4f), Vector3f(0.866f, 0, 0.5f),
                                           Vector3f(0, 1, 0));
  FrameScene frame() const {
    FrameScene f;
    f.camera.eye = Vector3f(1.8f, -4.2f, 2.4f);
    f.camera.target = Vector3f(-0.2f, 0.2f, -0.2f);
    f.meshes.push_back({&soil, kSoilColour, Eigen::Matrix4f::Identity(), DrawKind::Soil, 1, 0});
    f.meshes.push_back({&blade, kToolColour, blade_model, DrawKind::Tool, 0, 0});
    Lcg rng;
    for (int i = 0; i < 40; ++i) {
      const float x = 0.05f + 0.35f * rng.next(), y = -1.1f + 2.2f * rng.next();
      f.spheres.push_back({Vector3f(x, y, 0.1f + 0.1f * rng.next()), 0.05f + 0.03f * rng.next(),
                           kParticleColour});
    }
    // Slope lines as the paper's: a least-squares line through surface samples of each
    // slice in front of the blade (equal weights here), from the blade out to 1 m.
    for (int k = 0; k < 10; ++k) {
      const float y = -1.125f + 0.25f * k;
      double sx = 0, sz = 0, sxx = 0, sxz = 0;
      const int n = 23;
      for (int i = 0; i < n; ++i) {
        const float x = -0.1f + 1.1f * i / (n - 1);
        const float z = height(x, y);
        sx += x; sz += z; sxx += x * x; sxz += x * z;
      }
      const double b = (n * sxz - sx * sz) / (n * sxx - sx * sx), a = (sz - b * sx) / n;
      f.lines.push_back({Vector3f(-0.1f, y, float(a - 0.1 * b)), Vector3f(1.0f, y, float(a + b)),
                         kLineColour});
    }
    return f;
  }
};

std::string failureDir() { return (std::filesystem::current_path() / "render_failures").string(); }

std::string updateCommand() {
  return "TERRACUT_UPDATE_REFERENCES=1 ctest --test-dir '" +
         std::filesystem::current_path().string() + "' -R 'render regression'";
}

void checkAgainstReference(const std::string& name, const Image& img, const CompareOptions& opt) {
  const ReferenceCheck c =
      checkReference(name, img, TERRACUT_REFERENCE_DIR, failureDir(), opt, updateCommand());
  if (!c.passed) std::fprintf(stderr, "%s\n", c.message.c_str());
  INFO(c.message);
  CHECK(c.passed);
}

/// Pixel (x, y) of a camera projection computed here independently of the renderer.
Eigen::Vector2f project(const Camera& cam, const Vector3f& p, int w, int h) {
  const Vector3f f = (cam.target - cam.eye).normalized();
  const Vector3f s = f.cross(cam.up).normalized();
  const Vector3f u = s.cross(f);
  const Vector3f d = p - cam.eye;
  const float t = std::tan(0.5f * cam.fov_deg * std::numbers::pi_v<float> / 180.0f);
  const float ndc_x = d.dot(s) / d.dot(f) / (t * float(w) / float(h));
  const float ndc_y = d.dot(u) / d.dot(f) / t;
  return {0.5f * (ndc_x + 1.0f) * w, 0.5f * (1.0f - ndc_y) * h};  // rows from the top
}

}  // namespace

TEST_CASE("render: icosphere counts, unit radius and outward winding") {
  for (int n = 0; n <= 3; ++n) {
    const TriangleMesh m = icosphere(n);
    const size_t p = size_t(1) << (2 * n);  // 4^n
    CHECK(m.positions.size() == 10 * p + 2);
    CHECK(m.triangleCount() == 20 * p);
    for (const auto& v : m.positions) CHECK(v.norm() == doctest::Approx(1.0).scale(0).epsilon(1e-6));
    for (size_t t = 0; t < m.indices.size(); t += 3) {
      const Vector3f a = m.positions[m.indices[t]], b = m.positions[m.indices[t + 1]],
                     c = m.positions[m.indices[t + 2]];
      CHECK((b - a).cross(c - a).dot(a + b + c) > 0.0f);
    }
  }
  CHECK_THROWS_AS(icosphere(7), Error);
}

TEST_CASE("render: a missing shader directory is an error naming the path") {
  RendererOptions o;
  o.shader_dir = "/nonexistent/terracut-shaders";
  try {
    Renderer r(64, 32, o);
    FAIL("no error for a missing shader directory");
  } catch (const Error& e) {
    CHECK(std::string(e.what()).find("/nonexistent/terracut-shaders/") != std::string::npos);
  }
  CHECK_THROWS_AS(Renderer(0, 10), Error);
}

TEST_CASE("render: empty scene is the sky gradient, top row blue-ish, bottom pale") {
  Renderer r(kW, kH);
  MESSAGE(r.glInfo());
  const Image img = r.render(FrameScene());
  REQUIRE(img.width == kW);
  REQUIRE(img.height == kH);
  // background.frag: mix(horizon, top, height) with height = (row centre) / image height.
  const float top[3] = {0.66f, 0.78f, 0.90f}, hor[3] = {0.94f, 0.95f, 0.96f};
  for (int row : {0, kH / 2, kH - 1}) {
    const float t = (kH - row - 0.5f) / kH;
    for (int c = 0; c < 3; ++c) {
      const float expect = 255.0f * (hor[c] + (top[c] - hor[c]) * t);
      CHECK(std::abs(img.pixel(kW / 3, row)[c] - expect) <= 1.0f);
    }
  }
}

TEST_CASE("render: a sphere lands on the pixel of an independent projection, up is up") {
  Renderer r(kW, kH);
  FrameScene f;
  f.camera.eye = Vector3f(0, -5, 0);
  f.camera.target = Vector3f(0, 0, 0);
  f.camera.fov_deg = 45;
  const Vector3f centre(0.5f, 0.0f, 0.8f);  // right of and above the target
  f.spheres.push_back({centre, 0.1f, Vector3f(0.9f, 0.2f, 0.1f)});
  const Image img = r.render(f);
  const Eigen::Vector2f px = project(f.camera, centre, kW, kH);
  CHECK(px.x() == doctest::Approx(181.7).scale(0).epsilon(1e-3));
  CHECK(px.y() == doctest::Approx(55.2).scale(0).epsilon(1e-3));
  const uint8_t* p = img.pixel(int(px.x()), int(px.y()));
  CHECK(p[0] > 100);
  CHECK(p[0] > 2 * p[2]);  // the sky there is blue > 200
  // Mirrored about the centre (where a flipped or transposed image would put it): sky.
  const uint8_t* q = img.pixel(kW - 1 - int(px.x()), kH - 1 - int(px.y()));
  CHECK(q[2] > 200);
  CHECK(r.lastStats().spheres == 1);
  CHECK(r.lastStats().triangles == 20 << (2 * RendererOptions().sphere_subdivisions));
}

TEST_CASE("render: tool is red with flat shading, a line on the soil is white, behind the tool hidden") {
  Renderer r(kW, kH);
  const TriangleMesh ground = heightfield(-3, -3, 6, 6, 0.25f, [](float, float) { return 0.0f; });
  const TriangleMesh plate = toolMesh(TestBox(Vec3(-0.5, 0, -0.05), Vec3(0.5, 1.0, 0)));
  FrameScene f;
  f.camera.eye = Vector3f(0, -4, 3);
  f.camera.target = Vector3f(0, 0, 0);
  f.meshes.push_back({&ground, kSoilColour, Eigen::Matrix4f::Identity(), DrawKind::Soil, 0, 0});
  // Upright plate facing the camera (-y), bottom edge at y = -1.
  f.meshes.push_back({&plate, kToolColour,
                      bladeModel(Vector3f(0, -1, 0), Vector3f(0, -1, 0), Vector3f(1, 0, 0)),
                      DrawKind::Tool, 0, 0});
  // Line on the ground in the open, and one on the ground hidden behind the plate.
  f.lines.push_back({Vector3f(-2.5f, -2.0f, 0), Vector3f(-1.0f, -2.0f, 0), kLineColour});
  f.lines.push_back({Vector3f(-0.3f, 0.2f, 0), Vector3f(0.3f, 0.2f, 0), Vector3f(0, 1, 0)});
  f.line_width_px = 3;
  const Image img = r.render(f);

  const Eigen::Vector2f on_plate = project(f.camera, Vector3f(0, -1, 0.5f), kW, kH);
  const uint8_t* p = img.pixel(int(on_plate.x()), int(on_plate.y()));
  CHECK(p[0] > 3 * p[1]);
  CHECK(p[0] > 3 * p[2]);
  CHECK(p[0] > 100);
  const Eigen::Vector2f on_line = project(f.camera, Vector3f(-1.75f, -2.0f, 0), kW, kH);
  const uint8_t* l = img.pixel(int(on_line.x()), int(on_line.y()));
  for (int c = 0; c < 3; ++c) CHECK(l[c] > 235);
  // The hidden line, behind the plate: 35 % green over the red plate (hidden-line style),
  // and pure plate with hidden_line_opacity = 0.
  const Eigen::Vector2f hidden = project(f.camera, Vector3f(0, 0.2f, 0), kW, kH);
  const uint8_t* h = img.pixel(int(hidden.x()), int(hidden.y()));
  f.hidden_line_opacity = 0.0f;
  const Image no_hidden = r.render(f);
  const uint8_t* h0 = no_hidden.pixel(int(hidden.x()), int(hidden.y()));
  CHECK(h0[0] > 3 * h0[1]);  // red plate in front, not the green line
  CHECK(std::abs(h[1] - (0.35 * 255 + 0.65 * h0[1])) <= 2.0);
  CHECK(std::abs(h[0] - 0.65 * h0[0]) <= 2.0);
  // Drawn on top, the green line shows through the plate.
  f.lines_on_top = true;
  const Image top = r.render(f);
  const uint8_t* g = top.pixel(int(hidden.x()), int(hidden.y()));
  CHECK(g[1] > 200);
  CHECK(g[0] < 60);
}

TEST_CASE("render: cached meshes upload once per version and are evicted when unused") {
  RendererOptions o;
  o.cache_evict_frames = 2;
  Renderer r(kW, kH, o);
  TrenchScene s;
  FrameScene f = s.frame();
  const Image first = r.render(f);
  CHECK(r.lastStats().meshes_uploaded == 1);
  CHECK(r.lastStats().triangles == long(s.soil.triangleCount()));
  const Image second = r.render(f);
  CHECK(r.lastStats().meshes_uploaded == 0);
  CHECK(second == first);
  f.meshes[0].version = 7;
  r.render(f);
  CHECK(r.lastStats().meshes_uploaded == 1);
  // The same mesh as a key-0 (per-frame) upload draws the same picture.
  f.meshes[0].cache_key = 0;
  CHECK(r.render(f) == first);
  CHECK(r.lastStats().transient_uploads == 1);
  CHECK(r.lastStats().cache_entries == 1);  // key 1 unused for 1 frame: kept
  r.render(f);
  CHECK(r.lastStats().cache_entries == 0);  // unused for 2 frames: freed
  f.meshes[0].cache_key = 5;
  r.render(f);
  CHECK(r.lastStats().cache_entries == 1);
  r.releaseMesh(5);
  r.render(FrameScene());
  CHECK(r.lastStats().cache_entries == 0);
}

TEST_CASE("render: invalid input is rejected with an Error") {
  Renderer r(64, 36);
  TriangleMesh bad;
  bad.positions = {Vector3f(0, 0, 0), Vector3f(1, 0, 0), Vector3f(0, 1, 0)};
  bad.indices = {0, 1, 3};
  FrameScene f;
  f.meshes.push_back({&bad, kSoilColour, Eigen::Matrix4f::Identity(), DrawKind::Soil, 3, 0});
  CHECK_THROWS_AS(r.render(f), Error);
  f.meshes.clear();
  f.meshes.push_back({nullptr, kSoilColour, Eigen::Matrix4f::Identity(), DrawKind::Soil, 0, 0});
  CHECK_THROWS_AS(r.render(f), Error);
  FrameScene cam;
  cam.camera.target = cam.camera.eye;
  CHECK_THROWS_AS(r.render(cam), Error);
  cam = FrameScene();
  cam.camera.up = Vector3f(0, 0, 0);
  CHECK_THROWS_AS(r.render(cam), Error);
  // The renderer still works afterwards.
  CHECK(r.render(FrameScene()).width == 64);
}

TEST_CASE("render regression: determinism, same scene twice and on a fresh renderer") {
  BladeScene s;
  Renderer r1(kW, kH);
  const Image a = r1.render(s.frame());
  const Image b = r1.render(s.frame());
  CHECK(a == b);
  Renderer r2(kW, kH);
  CHECK(r2.render(s.frame()) == a);
}

TEST_CASE("render regression: soil trench") {
  Renderer r(kW, kH);
  TrenchScene s;
  checkAgainstReference("soil_trench", r.render(s.frame()), {8, 0.01});
}

TEST_CASE("render regression: blade cut") {
  Renderer r(kW, kH);
  BladeScene s;
  checkAgainstReference("blade_cut", r.render(s.frame()), {8, 0.01});
}
