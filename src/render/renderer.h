// Offline renderer (docs/model.md section 7): OSMesa (llvmpipe, no display, no GPU), OpenGL 3.3
// core, 4x MSAA, shaders loaded from files at run time.
//
//   Renderer r(1280, 720);               // throws Error if OSMesa or a shader fails
//   FrameScene s;  s.camera = ...;  s.meshes.push_back({&chunk, kSoilColour, I, Soil, key, ver});
//   Image img = r.render(s);              // RGB8, rows top to bottom
//   writePng("frames/frame_00000.png", img);
//
// Mesh cache: a MeshDraw with cache_key != 0 keeps its GPU buffers; the next frame with
// the same key and version draws them without touching the mesh data, a new version
// re-uploads. Entries not drawn for RendererOptions::cache_evict_frames consecutive frames
// are freed (a chunk whose surface vanished simply stops being drawn); releaseMesh() and
// clearMeshCache() free them at once. Key 0 is uploaded and freed within one frame.
//
// Threads: one OSMesa context per Renderer, made current on the calling thread by every
// render(); use a Renderer from one thread at a time. llvmpipe rasterises with
// LP_NUM_THREADS threads (default: core count) and its output does not depend on that
// number; never set LP_NUM_THREADS=0 (single-threaded mode is ~5x slower). The readback
// is single-threaded, and the same scene gives byte-identical images on one machine.
//
// This header has no OpenGL in it: the GL state lives behind a pointer to implementation.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "render/frame_scene.h"
#include "render/image.h"

namespace terracut {

/// The directory the shaders are read from when RendererOptions::shader_dir is empty, the
/// first of: $TERRACUT_SHADER_DIR; <executable dir>/../share/terracut/shaders (an install);
/// <executable dir>/shaders (a build tree: the build copies shaders/ there). A candidate
/// counts when it holds mesh.vert. Empty when none does.
std::string defaultShaderDir();

struct RendererOptions {
  std::string shader_dir;  ///< where mesh.vert etc. are read from; empty: defaultShaderDir()
  int samples = 4;                               ///< MSAA samples (llvmpipe's maximum is 4)
  int cache_evict_frames = 8;                    ///< free cache entries unused this many frames
  int sphere_subdivisions = 1;                   ///< icosphere level: 20 * 4^n triangles (80 at 1)
};

/// Counters of the last render() call.
struct RenderStats {
  int meshes_drawn = 0;
  int meshes_uploaded = 0;   ///< cached meshes uploaded (new key or new version)
  int transient_uploads = 0; ///< key-0 meshes
  int cache_entries = 0;     ///< after eviction
  long triangles = 0;        ///< meshes + sphere instances
  int spheres = 0;
  int lines = 0;
};

class Renderer {
 public:
  /// An OSMesa core-profile 3.3 context with a width x height [px] framebuffer.
  Renderer(int width, int height, const RendererOptions& options = {});
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  int width() const;
  int height() const;
  /// "4.5 (Core Profile) Mesa 22.3.6 / llvmpipe (...)" or similar.
  std::string glInfo() const;

  Image render(const FrameScene& scene);
  const RenderStats& lastStats() const;

  void releaseMesh(uint64_t cache_key);
  void clearMeshCache();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace terracut
