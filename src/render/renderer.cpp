#include "render/renderer.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <numbers>
#include <unordered_map>
#include <vector>

#include "core/error.h"
#include "render/gl_api.h"
#include "render/render_config.h"
#include "render/icosphere.h"
#include "render/shader_program.h"

namespace terracut {

namespace {

const Eigen::Vector3f kSkyTop{0.66f, 0.78f, 0.90f};      ///< display colour at the top edge
const Eigen::Vector3f kSkyHorizon{0.94f, 0.95f, 0.96f};  ///< display colour at the bottom edge

/// Right-handed look-at (OpenGL convention: the camera looks along -z of view space).
Eigen::Matrix4f lookAt(const Eigen::Vector3f& eye, const Eigen::Vector3f& target,
                       const Eigen::Vector3f& up) {
  const Eigen::Vector3f f = (target - eye).normalized();
  const Eigen::Vector3f s = f.cross(up).normalized();
  const Eigen::Vector3f u = s.cross(f);
  Eigen::Matrix4f m = Eigen::Matrix4f::Identity();
  m.row(0).head<3>() = s;
  m.row(1).head<3>() = u;
  m.row(2).head<3>() = -f;
  m(0, 3) = -s.dot(eye);
  m(1, 3) = -u.dot(eye);
  m(2, 3) = f.dot(eye);
  return m;
}

Eigen::Matrix4f perspective(float fovy_rad, float aspect, float znear, float zfar) {
  const float t = 1.0f / std::tan(0.5f * fovy_rad);
  Eigen::Matrix4f m = Eigen::Matrix4f::Zero();
  m(0, 0) = t / aspect;
  m(1, 1) = t;
  m(2, 2) = (zfar + znear) / (znear - zfar);
  m(2, 3) = 2.0f * zfar * znear / (znear - zfar);
  m(3, 2) = -1.0f;
  return m;
}

struct Bounds {
  Eigen::Vector3f lo = Eigen::Vector3f::Constant(std::numeric_limits<float>::max());
  Eigen::Vector3f hi = Eigen::Vector3f::Constant(-std::numeric_limits<float>::max());
  void extend(const Eigen::Vector3f& p) { lo = lo.cwiseMin(p); hi = hi.cwiseMax(p); }
  bool empty() const { return (lo.array() > hi.array()).any(); }
};

/// GPU copy of one TriangleMesh: interleaved position + normal, 32-bit indices.
struct GpuMesh {
  GLuint vao = 0, vbo = 0, ibo = 0;
  GLsizei index_count = 0;
  uint64_t version = 0;
  long last_used = 0;  ///< frame number
  Bounds bounds;       ///< local [m]

  void release() {
    if (ibo) glDeleteBuffers(1, &ibo);
    if (vbo) glDeleteBuffers(1, &vbo);
    if (vao) glDeleteVertexArrays(1, &vao);
    vao = vbo = ibo = 0;
    index_count = 0;
  }
};

void upload(GpuMesh& g, const TriangleMesh& mesh, const char* what) {
  const size_t nv = mesh.positions.size();
  const bool has_normals = mesh.normals.size() == nv;
  if (!mesh.normals.empty() && !has_normals)
    throw Error(std::string("render: ") + what + " has " + std::to_string(nv) +
                " positions but " + std::to_string(mesh.normals.size()) + " normals");
  if (mesh.indices.size() % 3 != 0)
    throw Error(std::string("render: ") + what + " index count " +
                std::to_string(mesh.indices.size()) + " is not a multiple of 3");
  for (uint32_t i : mesh.indices)
    if (i >= nv)
      throw Error(std::string("render: ") + what + " index " + std::to_string(i) +
                  " outside its " + std::to_string(nv) + " vertices");
  std::vector<float> data(nv * 6, 0.0f);
  g.bounds = Bounds();
  for (size_t i = 0; i < nv; ++i) {
    std::memcpy(&data[6 * i], mesh.positions[i].data(), 3 * sizeof(float));
    if (has_normals) std::memcpy(&data[6 * i + 3], mesh.normals[i].data(), 3 * sizeof(float));
    g.bounds.extend(mesh.positions[i]);
  }
  if (!g.vao) {
    glGenVertexArrays(1, &g.vao);
    glGenBuffers(1, &g.vbo);
    glGenBuffers(1, &g.ibo);
  }
  glBindVertexArray(g.vao);
  glBindBuffer(GL_ARRAY_BUFFER, g.vbo);
  glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(data.size() * sizeof(float)),
               data.data(), GL_STATIC_DRAW);
  glEnableVertexAttribArray(0);
  glVertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, 6 * sizeof(float), nullptr);
  glEnableVertexAttribArray(1);
  glVertexAttribPointer(1, 3, GL_FLOAT, GL_FALSE, 6 * sizeof(float),
                        reinterpret_cast<void*>(3 * sizeof(float)));
  glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, g.ibo);
  glBufferData(GL_ELEMENT_ARRAY_BUFFER,
               static_cast<GLsizeiptr>(mesh.indices.size() * sizeof(uint32_t)),
               mesh.indices.data(), GL_STATIC_DRAW);
  g.index_count = static_cast<GLsizei>(mesh.indices.size());
  glBindVertexArray(0);
}

void releaseTransient(std::vector<GpuMesh>& meshes) {
  for (GpuMesh& g : meshes) g.release();
  meshes.clear();
}

void checkGl(const char* where) {
  const GLenum e = glGetError();
  if (e != GL_NO_ERROR)
    throw Error(std::string("OpenGL error 0x") + [&] {
      char buf[16];
      std::snprintf(buf, sizeof buf, "%04x", e);
      return std::string(buf);
    }() + " in " + where);
}

}  // namespace

struct Renderer::Impl {
  int width = 0, height = 0;
  RendererOptions options;
  OSMesaContext ctx = nullptr;
  std::vector<uint8_t> buffer;  ///< OSMesa's RGBA colour buffer, rows bottom to top
  GLuint fbo = 0, colour_rb = 0, depth_rb = 0;
  int samples = 0;

  GLuint bg_prog = 0, mesh_prog = 0, sphere_prog = 0, line_prog = 0;
  GLuint empty_vao = 0;
  GpuMesh sphere_mesh;
  GLuint sphere_instances = 0;  ///< per instance: centre, radius, colour (7 floats)
  GLuint line_vao = 0, line_corners = 0, line_instances = 0;

  std::unordered_map<uint64_t, GpuMesh> cache;
  long frame = 0;
  RenderStats stats;

  void makeCurrent() {
    if (!OSMesaMakeCurrent(ctx, buffer.data(), GL_UNSIGNED_BYTE, width, height))
      throw Error("OSMesaMakeCurrent failed");
  }
  /// Projection, view and light direction of one frame.
  struct View {
    Eigen::Matrix4f view, proj, view_proj;
    Eigen::Vector3f light;  ///< unit vector towards the key light, world frame
  };

  void init();
  void destroy();
  Image render(const FrameScene& scene);

  // The phases of render(), in order.
  static void checkCamera(const Camera& cam);
  std::vector<const GpuMesh*> uploadMeshes(const FrameScene& scene,
                                           std::vector<GpuMesh>& transient);
  View fitView(const FrameScene& scene, const std::vector<const GpuMesh*>& gpu) const;
  void drawBackground();
  static void setShadingUniforms(GLuint prog, const FrameScene& scene, const View& v);
  void drawMeshes(const FrameScene& scene, const std::vector<const GpuMesh*>& gpu, const View& v);
  void drawSpheres(const FrameScene& scene, const View& v);
  void drawLines(const FrameScene& scene, const View& v);
  void evictStale();
  Image readImage() const;
};

void Renderer::Impl::init() {
  const int attribs[] = {OSMESA_FORMAT,       OSMESA_RGBA,
                         OSMESA_DEPTH_BITS,   0,  // depth lives in the MSAA FBO
                         OSMESA_STENCIL_BITS, 0,
                         OSMESA_ACCUM_BITS,   0,
                         OSMESA_PROFILE,      OSMESA_CORE_PROFILE,
                         OSMESA_CONTEXT_MAJOR_VERSION, 3,
                         OSMESA_CONTEXT_MINOR_VERSION, 3,
                         0};
  ctx = OSMesaCreateContextAttribs(attribs, nullptr);
  if (!ctx) throw Error("OSMesaCreateContextAttribs (core profile 3.3) failed");
  buffer.assign(static_cast<size_t>(width) * height * 4, 0);
  makeCurrent();

  GLint max_samples = 0;
  glGetIntegerv(GL_MAX_SAMPLES, &max_samples);
  samples = std::clamp(options.samples, 0, std::max(0, int(max_samples)));
  glGenFramebuffers(1, &fbo);
  glBindFramebuffer(GL_FRAMEBUFFER, fbo);
  glGenRenderbuffers(1, &colour_rb);
  glBindRenderbuffer(GL_RENDERBUFFER, colour_rb);
  glRenderbufferStorageMultisample(GL_RENDERBUFFER, samples, GL_RGBA8, width, height);
  glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, colour_rb);
  glGenRenderbuffers(1, &depth_rb);
  glBindRenderbuffer(GL_RENDERBUFFER, depth_rb);
  glRenderbufferStorageMultisample(GL_RENDERBUFFER, samples, GL_DEPTH_COMPONENT24, width,
                                   height);
  glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, depth_rb);
  if (glCheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE)
    throw Error("render: the " + std::to_string(samples) + "x multisampled framebuffer of " +
                std::to_string(width) + "x" + std::to_string(height) + " is incomplete");

  const std::string dir = options.shader_dir.empty() ? defaultShaderDir() : options.shader_dir;
  if (dir.empty())
    throw Error("render: no shader directory: set TERRACUT_SHADER_DIR, or install terracut "
                "(<prefix>/share/terracut/shaders) or run it from its build tree (<build>/shaders)");
  bg_prog = detail::buildProgram(dir, "background.vert", "background.frag");
  mesh_prog = detail::buildProgram(dir, "mesh.vert", "mesh.frag");
  sphere_prog = detail::buildProgram(dir, "sphere.vert", "mesh.frag");
  line_prog = detail::buildProgram(dir, "line.vert", "line.frag");

  glGenVertexArrays(1, &empty_vao);

  upload(sphere_mesh, icosphere(options.sphere_subdivisions), "icosphere");
  glBindVertexArray(sphere_mesh.vao);
  glGenBuffers(1, &sphere_instances);
  glBindBuffer(GL_ARRAY_BUFFER, sphere_instances);
  glEnableVertexAttribArray(2);
  glVertexAttribPointer(2, 4, GL_FLOAT, GL_FALSE, 7 * sizeof(float), nullptr);
  glVertexAttribDivisor(2, 1);
  glEnableVertexAttribArray(3);
  glVertexAttribPointer(3, 3, GL_FLOAT, GL_FALSE, 7 * sizeof(float),
                        reinterpret_cast<void*>(4 * sizeof(float)));
  glVertexAttribDivisor(3, 1);
  glBindVertexArray(0);

  // Line quads: 4 corners of a triangle strip, instanced per line.
  const float corners[] = {0, -1, 0, 1, 1, -1, 1, 1};
  glGenVertexArrays(1, &line_vao);
  glBindVertexArray(line_vao);
  glGenBuffers(1, &line_corners);
  glBindBuffer(GL_ARRAY_BUFFER, line_corners);
  glBufferData(GL_ARRAY_BUFFER, sizeof corners, corners, GL_STATIC_DRAW);
  glEnableVertexAttribArray(0);
  glVertexAttribPointer(0, 2, GL_FLOAT, GL_FALSE, 2 * sizeof(float), nullptr);
  glGenBuffers(1, &line_instances);
  glBindBuffer(GL_ARRAY_BUFFER, line_instances);
  for (int a = 1; a <= 3; ++a) {
    glEnableVertexAttribArray(a);
    glVertexAttribPointer(a, 3, GL_FLOAT, GL_FALSE, 9 * sizeof(float),
                          reinterpret_cast<void*>((a - 1) * 3 * sizeof(float)));
    glVertexAttribDivisor(a, 1);
  }
  glBindVertexArray(0);
  checkGl("Renderer initialisation");
}

void Renderer::Impl::destroy() {
  if (!ctx) return;
  makeCurrent();
  for (auto& [key, g] : cache) g.release();
  cache.clear();
  sphere_mesh.release();
  const GLuint buffers[] = {sphere_instances, line_corners, line_instances};
  glDeleteBuffers(3, buffers);
  glDeleteVertexArrays(1, &line_vao);
  glDeleteVertexArrays(1, &empty_vao);
  for (GLuint p : {bg_prog, mesh_prog, sphere_prog, line_prog})
    if (p) glDeleteProgram(p);
  glDeleteRenderbuffers(1, &colour_rb);
  glDeleteRenderbuffers(1, &depth_rb);
  glDeleteFramebuffers(1, &fbo);
  OSMesaDestroyContext(ctx);
  ctx = nullptr;
}

void Renderer::Impl::checkCamera(const Camera& cam) {
  if (cameraFault(cam.eye, cam.target, cam.up) != CameraFault::None)
    throw Error("render: degenerate camera (eye == target, or up parallel to the view)");
  if (!(cam.fov_deg > 0.0f && cam.fov_deg < 180.0f))
    throw Error("render: camera fov_deg must be in (0, 180), got " + std::to_string(cam.fov_deg));
}

std::vector<const GpuMesh*> Renderer::Impl::uploadMeshes(const FrameScene& scene,
                                                         std::vector<GpuMesh>& transient) {
  std::vector<const GpuMesh*> gpu(scene.meshes.size(), nullptr);
  transient.reserve(scene.meshes.size());
  for (size_t i = 0; i < scene.meshes.size(); ++i) {
    const MeshDraw& d = scene.meshes[i];
    if (!d.mesh) throw Error("render: mesh draw " + std::to_string(i) + " has no mesh");
    if (d.mesh->indices.empty()) continue;
    const std::string what = "mesh draw " + std::to_string(i);
    if (d.cache_key == 0) {
      transient.emplace_back();
      try {
        upload(transient.back(), *d.mesh, what.c_str());
      } catch (...) {
        releaseTransient(transient);
        throw;
      }
      ++stats.transient_uploads;
    } else {
      auto [it, inserted] = cache.try_emplace(d.cache_key);
      GpuMesh& g = it->second;
      if (inserted || g.version != d.version) {
        try {
          upload(g, *d.mesh, what.c_str());
        } catch (...) {
          releaseTransient(transient);
          g.release();
          cache.erase(it);
          throw;
        }
        g.version = d.version;
        ++stats.meshes_uploaded;
      }
      g.last_used = frame;
    }
  }
  size_t t = 0;
  for (size_t i = 0; i < scene.meshes.size(); ++i) {
    const MeshDraw& d = scene.meshes[i];
    if (d.mesh->indices.empty()) continue;
    gpu[i] = d.cache_key == 0 ? &transient[t++] : &cache.at(d.cache_key);
  }
  return gpu;
}

Renderer::Impl::View Renderer::Impl::fitView(const FrameScene& scene,
                                             const std::vector<const GpuMesh*>& gpu) const {
  const Camera& cam = scene.camera;
  // Near and far planes fitted to what is drawn, so the 24-bit depth buffer is spent where
  // the geometry is.
  const Eigen::Vector3f fwd = (cam.target - cam.eye).normalized();
  float dmin = std::numeric_limits<float>::max(), dmax = 0.0f;
  auto depthOf = [&](const Eigen::Vector3f& p, float r) {
    const float d = (p - cam.eye).dot(fwd);
    dmin = std::min(dmin, d - r);
    dmax = std::max(dmax, d + r);
  };
  for (size_t i = 0; i < scene.meshes.size(); ++i) {
    if (!gpu[i]) continue;
    const Bounds& b = gpu[i]->bounds;
    for (int c = 0; c < 8; ++c) {
      const Eigen::Vector3f p((c & 1) ? b.hi.x() : b.lo.x(), (c & 2) ? b.hi.y() : b.lo.y(),
                              (c & 4) ? b.hi.z() : b.lo.z());
      depthOf((scene.meshes[i].model * p.homogeneous()).head<3>(), 0.0f);
    }
  }
  for (const SphereDraw& s : scene.spheres) depthOf(s.centre, s.radius);
  for (const LineDraw& l : scene.lines) {
    depthOf(l.a, 0.0f);
    depthOf(l.b, 0.0f);
  }
  float zfar = dmax > 0.0f ? dmax * 1.02f + 1e-3f : 100.0f;
  float znear = std::max({dmin * 0.98f, zfar * 1e-4f, 1e-3f});
  if (znear >= zfar) znear = zfar * 1e-4f;
  const float aspect = float(width) / float(height);
  View v;
  v.view = lookAt(cam.eye, cam.target, cam.up);
  v.proj = perspective(cam.fov_deg * std::numbers::pi_v<float> / 180.0f, aspect, znear, zfar);
  v.view_proj = v.proj * v.view;

  // Key light from above, behind the viewer's left shoulder (camera-relative in azimuth, so
  // every view shows lit and shaded faces; a fixed elevation of about 47 deg, low enough for
  // slopes to contrast with flat ground).
  Eigen::Vector3f fwd_h(fwd.x(), fwd.y(), 0.0f);
  if (fwd_h.norm() < 1e-3f) fwd_h = Eigen::Vector3f(cam.up.x(), cam.up.y(), 0.0f);
  if (fwd_h.norm() < 1e-3f) fwd_h = Eigen::Vector3f(1.0f, 0.0f, 0.0f);
  fwd_h.normalize();
  const Eigen::Vector3f right_h = fwd_h.cross(Eigen::Vector3f::UnitZ());
  v.light = (-0.7f * right_h - 0.3f * fwd_h + 0.8f * Eigen::Vector3f::UnitZ()).normalized();
  return v;
}

void Renderer::Impl::drawBackground() {
  glBindFramebuffer(GL_FRAMEBUFFER, fbo);
  glViewport(0, 0, width, height);
  glDisable(GL_CULL_FACE);  // soil is seen from both sides at the grid boundary and in cuts
  glClearDepth(1.0);
  glClear(GL_DEPTH_BUFFER_BIT);

  // Background: depth test off, nothing written to depth.
  glDisable(GL_DEPTH_TEST);
  glDepthMask(GL_FALSE);
  glUseProgram(bg_prog);
  glUniform3fv(detail::uniform(bg_prog, "u_sky_top"), 1, kSkyTop.data());
  glUniform3fv(detail::uniform(bg_prog, "u_sky_horizon"), 1, kSkyHorizon.data());
  glBindVertexArray(empty_vao);
  glDrawArrays(GL_TRIANGLES, 0, 3);

  glEnable(GL_DEPTH_TEST);
  glDepthFunc(GL_LESS);
  glDepthMask(GL_TRUE);
}

void Renderer::Impl::setShadingUniforms(GLuint prog, const FrameScene& scene, const View& v) {
  glUniformMatrix4fv(detail::uniform(prog, "u_view_proj"), 1, GL_FALSE, v.view_proj.data());
  glUniform3fv(detail::uniform(prog, "u_eye"), 1, scene.camera.eye.data());
  glUniform3fv(detail::uniform(prog, "u_light_dir"), 1, v.light.data());
  glUniform1f(detail::uniform(prog, "u_contour_spacing"), std::max(0.0f, scene.contour_spacing));
  glUniform1f(detail::uniform(prog, "u_grid_spacing"),
              scene.ground_grid ? std::max(0.0f, scene.grid_spacing) : 0.0f);
}

void Renderer::Impl::drawMeshes(const FrameScene& scene, const std::vector<const GpuMesh*>& gpu,
                                const View& v) {
  glUseProgram(mesh_prog);
  setShadingUniforms(mesh_prog, scene, v);
  const GLint u_model = detail::uniform(mesh_prog, "u_model");
  const GLint u_nmat = detail::uniform(mesh_prog, "u_normal_matrix");
  const GLint u_colour = detail::uniform(mesh_prog, "u_colour");
  const GLint u_kind = detail::uniform(mesh_prog, "u_kind");
  for (size_t i = 0; i < scene.meshes.size(); ++i) {
    if (!gpu[i]) continue;
    const MeshDraw& d = scene.meshes[i];
    const Eigen::Matrix3f nmat = d.model.topLeftCorner<3, 3>().inverse().transpose();
    glUniformMatrix4fv(u_model, 1, GL_FALSE, d.model.data());
    glUniformMatrix3fv(u_nmat, 1, GL_FALSE, nmat.data());
    glUniform3fv(u_colour, 1, d.colour.data());
    glUniform1i(u_kind, static_cast<int>(d.kind));
    glBindVertexArray(gpu[i]->vao);
    glDrawElements(GL_TRIANGLES, gpu[i]->index_count, GL_UNSIGNED_INT, nullptr);
    ++stats.meshes_drawn;
    stats.triangles += gpu[i]->index_count / 3;
  }
}

void Renderer::Impl::drawSpheres(const FrameScene& scene, const View& v) {
  if (scene.spheres.empty()) return;
  std::vector<float> inst;
  inst.reserve(scene.spheres.size() * 7);
  for (const SphereDraw& s : scene.spheres) {
    inst.insert(inst.end(), {s.centre.x(), s.centre.y(), s.centre.z(), s.radius});
    inst.insert(inst.end(), {s.colour.x(), s.colour.y(), s.colour.z()});
  }
  glUseProgram(sphere_prog);
  setShadingUniforms(sphere_prog, scene, v);
  glUniform1i(detail::uniform(sphere_prog, "u_kind"), 3);
  glBindBuffer(GL_ARRAY_BUFFER, sphere_instances);
  glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(inst.size() * sizeof(float)),
               inst.data(), GL_STREAM_DRAW);
  glBindVertexArray(sphere_mesh.vao);
  glDrawElementsInstanced(GL_TRIANGLES, sphere_mesh.index_count, GL_UNSIGNED_INT, nullptr,
                          static_cast<GLsizei>(scene.spheres.size()));
  stats.spheres = static_cast<int>(scene.spheres.size());
  stats.triangles += long(sphere_mesh.index_count / 3) * stats.spheres;
}

void Renderer::Impl::drawLines(const FrameScene& scene, const View& v) {
  if (scene.lines.empty()) return;
  std::vector<float> inst;
  inst.reserve(scene.lines.size() * 9);
  for (const LineDraw& l : scene.lines) {
    inst.insert(inst.end(), {l.a.x(), l.a.y(), l.a.z(), l.b.x(), l.b.y(), l.b.z()});
    inst.insert(inst.end(), {l.colour.x(), l.colour.y(), l.colour.z()});
  }
  const float width_px =
      scene.line_width_px > 0.0f ? scene.line_width_px : std::max(1.5f, height / 300.0f);
  glUseProgram(line_prog);
  glUniformMatrix4fv(detail::uniform(line_prog, "u_view"), 1, GL_FALSE, v.view.data());
  glUniformMatrix4fv(detail::uniform(line_prog, "u_proj"), 1, GL_FALSE, v.proj.data());
  glUniform2f(detail::uniform(line_prog, "u_viewport"), float(width), float(height));
  glUniform1f(detail::uniform(line_prog, "u_width_px"), width_px);
  glUniform1f(detail::uniform(line_prog, "u_depth_bias"), std::clamp(scene.line_depth_bias, 0.0f, 0.5f));
  glBindBuffer(GL_ARRAY_BUFFER, line_instances);
  glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(inst.size() * sizeof(float)),
               inst.data(), GL_STREAM_DRAW);
  glBindVertexArray(line_vao);
  const GLint u_alpha = detail::uniform(line_prog, "u_alpha");
  const GLsizei n_lines = static_cast<GLsizei>(scene.lines.size());
  glUniform1f(u_alpha, 1.0f);
  if (scene.lines_on_top) {
    glDisable(GL_DEPTH_TEST);
    glDrawArraysInstanced(GL_TRIANGLE_STRIP, 0, 4, n_lines);
    glEnable(GL_DEPTH_TEST);
  } else {
    // Pass 1: the visible parts, solid. Pass 2: the parts behind soil or tool, blended
    // at hidden_line_opacity and without depth writes (hidden-line style of a figure).
    glDrawArraysInstanced(GL_TRIANGLE_STRIP, 0, 4, n_lines);
    const float hidden = std::clamp(scene.hidden_line_opacity, 0.0f, 1.0f);
    if (hidden > 0.0f) {
      glDepthFunc(GL_GREATER);
      glDepthMask(GL_FALSE);
      glEnable(GL_BLEND);
      glBlendFunc(GL_SRC_ALPHA, GL_ONE_MINUS_SRC_ALPHA);
      glUniform1f(u_alpha, hidden);
      glDrawArraysInstanced(GL_TRIANGLE_STRIP, 0, 4, n_lines);
      glDisable(GL_BLEND);
      glDepthMask(GL_TRUE);
      glDepthFunc(GL_LESS);
    }
  }
  stats.lines = static_cast<int>(scene.lines.size());
}

void Renderer::Impl::evictStale() {
  for (auto it = cache.begin(); it != cache.end();) {
    if (frame - it->second.last_used >= options.cache_evict_frames) {
      it->second.release();
      it = cache.erase(it);
    } else {
      ++it;
    }
  }
  stats.cache_entries = static_cast<int>(cache.size());
}

Image Renderer::Impl::readImage() const {
  // OSMesa's buffer is bottom-up RGBA; the image is top-down RGB.
  Image img(width, height);
  for (int y = 0; y < height; ++y) {
    const uint8_t* src = buffer.data() + 4 * static_cast<size_t>(height - 1 - y) * width;
    uint8_t* dst = img.pixel(0, y);
    for (int x = 0; x < width; ++x) {
      dst[3 * x] = src[4 * x];
      dst[3 * x + 1] = src[4 * x + 1];
      dst[3 * x + 2] = src[4 * x + 2];
    }
  }
  return img;
}

// One frame in phases: check the camera, upload new or changed meshes (the depth range needs
// every mesh's bounds), fit the view, draw background / meshes / spheres / lines, resolve the
// multisampled image, evict meshes not drawn for a while, read the pixels back.
Image Renderer::Impl::render(const FrameScene& scene) {
  makeCurrent();
  ++frame;
  stats = RenderStats();
  checkCamera(scene.camera);

  std::vector<GpuMesh> transient;
  const std::vector<const GpuMesh*> gpu = uploadMeshes(scene, transient);
  const View v = fitView(scene, gpu);

  drawBackground();
  drawMeshes(scene, gpu, v);
  drawSpheres(scene, v);
  drawLines(scene, v);
  glBindVertexArray(0);

  // Resolve the multisampled image into OSMesa's single-sampled buffer and read it.
  glBindFramebuffer(GL_READ_FRAMEBUFFER, fbo);
  glBindFramebuffer(GL_DRAW_FRAMEBUFFER, 0);
  glBlitFramebuffer(0, 0, width, height, 0, 0, width, height, GL_COLOR_BUFFER_BIT, GL_NEAREST);
  glBindFramebuffer(GL_FRAMEBUFFER, 0);
  glFinish();
  releaseTransient(transient);
  checkGl("Renderer::render");

  evictStale();
  return readImage();
}

Renderer::Renderer(int width, int height, const RendererOptions& options)
    : impl_(std::make_unique<Impl>()) {
  if (width <= 0 || height <= 0 || width > 8192 || height > 8192)
    throw Error("Renderer: size must be in 1..8192 px, got " + std::to_string(width) + "x" +
                std::to_string(height));
  if (options.cache_evict_frames < 1)
    throw Error("Renderer: cache_evict_frames must be >= 1");
  impl_->width = width;
  impl_->height = height;
  impl_->options = options;
  try {
    impl_->init();
  } catch (...) {
    impl_->destroy();
    throw;
  }
}

Renderer::~Renderer() {
  if (impl_) impl_->destroy();
}

int Renderer::width() const { return impl_->width; }
int Renderer::height() const { return impl_->height; }

std::string Renderer::glInfo() const {
  impl_->makeCurrent();
  auto str = [](GLenum e) {
    const GLubyte* s = glGetString(e);
    return s ? std::string(reinterpret_cast<const char*>(s)) : std::string("?");
  };
  return str(GL_VERSION) + " / " + str(GL_RENDERER) + " / " + std::to_string(impl_->samples) +
         "x MSAA";
}

Image Renderer::render(const FrameScene& scene) { return impl_->render(scene); }
const RenderStats& Renderer::lastStats() const { return impl_->stats; }

void Renderer::releaseMesh(uint64_t cache_key) {
  auto it = impl_->cache.find(cache_key);
  if (it == impl_->cache.end()) return;
  impl_->makeCurrent();
  it->second.release();
  impl_->cache.erase(it);
}

void Renderer::clearMeshCache() {
  impl_->makeCurrent();
  for (auto& [key, g] : impl_->cache) g.release();
  impl_->cache.clear();
}

}  // namespace terracut
