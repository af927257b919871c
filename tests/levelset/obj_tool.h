// Test helper: a mesh tool read from OBJ text, through a file that is removed afterwards
// (makeMeshTool reads files only).
#pragma once

#include <doctest/doctest.h>

#include <cstdio>
#include <memory>
#include <string>

#include "levelset/tool_shape.h"

namespace terracut::testing {

/// Writes `obj` to `path`, loads it as a mesh tool, removes the file.
inline std::unique_ptr<ToolShape> objTool(const std::string& path, const char* obj) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  REQUIRE(f != nullptr);
  std::fputs(obj, f);
  std::fclose(f);
  auto tool = makeMeshTool(path);
  std::remove(path.c_str());
  return tool;
}

/// The unit cube [0, 1]^3, quads counter-clockwise seen from outside.
inline constexpr const char* kUnitCubeObj =
    "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nv 0 0 1\nv 1 0 1\nv 0 1 1\nv 1 1 1\n"
    "f 1 5 7 3\nf 2 4 8 6\nf 1 2 6 5\nf 3 7 8 4\nf 1 3 4 2\nf 5 6 8 7\n";

}  // namespace terracut::testing
