#include "app/frame_writer.h"

#include <cstdio>

#include "core/error.h"
#include "mesh/chunked_mesher.h"
#include "particles/particle_system.h"
#include "render/frame_scene.h"
#include "render/image.h"
#include "render/renderer.h"
#include "scene/motion.h"

namespace terracut::app {

namespace {

/// A box of half-thickness r around the segment a-b (an arm link), world coordinates; its
/// positions relative to `origin`.
void addLink(TriangleMesh& m, const Vec3& a, const Vec3& b, double r, const Vec3& side_hint, const Vec3& origin) {
  const Vec3 d = b - a;
  if (d.norm() < 1e-9) return;
  const Vec3 t = d.normalized();
  Vec3 s = side_hint - side_hint.dot(t) * t;
  if (s.norm() < 1e-6) s = t.unitOrthogonal();
  s.normalize();
  const Vec3 u = t.cross(s);
  const uint32_t base = uint32_t(m.positions.size());
  for (int c = 0; c < 8; ++c) {
    const Vec3 p = ((c & 1) ? b : a) + (((c >> 1) & 1) ? r : -r) * s + (((c >> 2) & 1) ? r : -r) * u;
    m.positions.push_back((p - origin).cast<float>());
    m.normals.push_back(Eigen::Vector3f::Zero());
  }
  static const int faces[12][3] = {{0, 2, 3}, {0, 3, 1}, {4, 5, 7}, {4, 7, 6}, {0, 1, 5}, {0, 5, 4},
                                   {2, 6, 7}, {2, 7, 3}, {0, 4, 6}, {0, 6, 2}, {1, 3, 7}, {1, 7, 5}};
  for (const auto& f : faces)
    for (int k = 0; k < 3; ++k) m.indices.push_back(base + uint32_t(f[k]));
}

Eigen::Vector3f f3(const Vec3& v) { return v.cast<float>(); }

}  // namespace

struct FrameWriter::Impl {
  std::unique_ptr<Renderer> renderer;
  TriangleMesh tool_mesh;
  Scene scene;
};

FrameWriter::FrameWriter(const Scene& scene, const std::filesystem::path& frames_dir)
    : impl_(std::make_unique<Impl>()), dir_(frames_dir) {
  std::error_code ec;
  std::filesystem::create_directories(dir_, ec);
  if (ec) throw OutputError("cannot create " + dir_.string() + ": " + ec.message());
  impl_->renderer = std::make_unique<Renderer>(scene.render.width, scene.render.height);
  impl_->scene = scene;
}

FrameWriter::~FrameWriter() = default;

void FrameWriter::write(Simulation& sim) {
  const Scene& sc = impl_->scene;
  ChunkedMesher* mesher = sim.mesher();
  if (!mesher) throw Error("frame writer: the simulation keeps no mesh");
  // The frame is drawn in floats relative to the soil mesh's origin (a multiple of 1024 m near
  // the grid, 0 near the world origin): every world point is moved there in double first.
  const Vec3 o = mesher->positionOrigin();
  auto rel = [&o](const Vec3& p) { return f3(p - o); };
  FrameScene fs;
  fs.camera.eye = rel(sc.render.camera.eye);
  fs.camera.target = rel(sc.render.camera.target);
  fs.camera.up = f3(sc.render.camera.up);
  fs.camera.fov_deg = float(sc.render.camera.fov_deg);
  fs.ground_grid = sc.render.ground_grid;
  const Vec3i cd = mesher->chunkDims();
  for (const auto& [key, mesh] : mesher->chunks()) {
    MeshDraw d;
    d.mesh = &mesh;
    d.kind = DrawKind::Soil;
    d.cache_key = 1 + uint64_t((int64_t(key.z) * cd.y() + key.y) * cd.x() + key.x);
    d.version = sim.chunkRevision(key);
    fs.meshes.push_back(d);
  }
  if (impl_->tool_mesh.positions.empty()) impl_->tool_mesh = toolMesh(sim.tool());
  MeshDraw tool;
  tool.mesh = &impl_->tool_mesh;
  tool.kind = DrawKind::Tool;
  tool.colour = kToolColour;
  Pose tool_pose = sim.toolState().pose;
  tool_pose.position -= o;
  tool.model = poseMatrix(tool_pose);
  tool.cache_key = ~uint64_t(0);
  tool.version = 1;
  fs.meshes.push_back(tool);

  // Machine parts: the links of a joint chain, from pivot to pivot and on to the tool top.
  TriangleMesh parts;
  if (sc.tool.motion.type == MotionType::Joints) {
    const auto joints = jointPoses(sc.tool.motion, sim.time());
    const Pose& tp = sim.toolState().pose;
    // The top of the tool: its farthest local extent up from the cutting edge (+y).
    const Vec3 tool_top = tp.toWorld(Vec3(0, sim.tool().localBounds().hi.y(), 0));
    const Vec3 side = tp.dirToWorld(Vec3::UnitX());
    for (size_t j = 0; j < joints.size(); ++j) {
      const Vec3 a = joints[j].position;
      const Vec3 b = j + 1 < joints.size() ? joints[j + 1].position : tool_top;
      addLink(parts, a, b, 0.3, side, o);
    }
    if (!parts.indices.empty()) {
      MeshDraw p;
      p.mesh = &parts;
      p.kind = DrawKind::Part;
      p.colour = kPartColour;
      fs.meshes.push_back(p);
    }
  }

  if (const ParticleSystem* ps = sim.particles()) {
    const float r = float(ps->radius());
    for (const auto& p : ps->particles()) fs.spheres.push_back({rel(p.position), r, kParticleColour});
    // The carried soil (a bucket's, docs/model.md section 6): its particles where they came
    // to rest in the tool, moving with it.
    for (const Vec3& local : ps->carriedLocal())
      fs.spheres.push_back({rel(sim.toolState().pose.toWorld(local)), r, kParticleColour});
  }
  if (sc.render.slope_lines) {
    for (const auto& s : sim.cutting().slices)
      if (s.active) fs.lines.push_back({rel(s.line_a), rel(s.line_b), kLineColour});
  }

  const Image img = impl_->renderer->render(fs);
  char name[64];
  std::snprintf(name, sizeof name, "frame_%05d.png", count_);
  writePng((dir_ / name).string(), img);
  ++count_;
}

}  // namespace terracut::app
