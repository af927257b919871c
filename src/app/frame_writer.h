// Turns the simulation state of a step into a rendered PNG frame: soil chunk meshes, the
// red tool, particles, white slope lines (docs/model.md section 7).
#pragma once

#include <filesystem>
#include <memory>

#include "scene/scene.h"
#include "sim/simulation.h"

namespace terracut::app {

class FrameWriter {
 public:
  FrameWriter(const Scene& scene, const std::filesystem::path& frames_dir);
  ~FrameWriter();
  /// Render the current state as frames/frame_%05d.png (numbered by call).
  void write(Simulation& sim);
  int count() const { return count_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::filesystem::path dir_;
  int count_ = 0;
};

}  // namespace terracut::app
