// Shared helpers of the sim tests: tiny scenes built in code, running the `terracut` binary,
// scratch folders, JSON walking.
#pragma once

#include <doctest/doctest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <nlohmann/json.hpp>

namespace terracut::simtest {

namespace fs = std::filesystem;

/// A tiny flat-ground cut: a 1 m wide, 1 m long plate at 60 deg rake (docs/model.md section 10's
/// example pose), 0.3 m deep, moving at 1 m/s through a dx = 0.1 grid. The grid reaches
/// 3.5 m in front of the tool: the grid's own boundary faces are soil surface too, and a
/// boundary within the slope march (cutting.slope_march, here 1 m) would bend the slope line.
inline nlohmann::json tinyCutScene() {
  return nlohmann::json::parse(R"({
    "name": "sim_tiny_cut",
    "dt": 0.02, "duration": 0.2,
    "grid": {"dx": 0.1, "min": [-1, -1, -1], "max": [3.5, 1, 0.6]},
    "terrain": {"type": "plane", "height": 0.0},
    "tool": {
      "shape": {"type": "plate", "width": 1.0, "length": 1.0, "thickness": 0.05},
      "pose": {"position": [0, 0, -0.3], "normal": [0.866, 0, 0.5], "width_axis": [0, 1, 0]},
      "motion": {"type": "linear", "velocity": [1, 0, 0]}
    },
    "cutting": {"slice_width": 0.1, "slope_march": 1.0},
    "particles": {"enabled": false},
    "render": {"enabled": false}
  })");
}

/// A fresh, empty scratch folder under the system temp dir (removed first if present).
inline fs::path scratchDir(const std::string& name) {
  const fs::path p = fs::temp_directory_path() / ("terracut_test_sim_" + std::to_string(::getpid())) / name;
  fs::remove_all(p);
  fs::create_directories(p);
  return p;
}

/// Remove a scratch folder and, once empty, the per-process folder holding it.
inline void removeScratch(const fs::path& dir) {
  std::error_code ec;
  fs::remove_all(dir, ec);
  fs::remove(dir.parent_path(), ec);  // only succeeds when empty
}

inline void writeText(const fs::path& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  REQUIRE(out.good());
  out << text;
}

inline std::string readText(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  REQUIRE_MESSAGE(in.good(), "cannot read " << path.string());
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

inline nlohmann::json readJson(const fs::path& path) { return nlohmann::json::parse(readText(path)); }

struct CommandResult {
  int code = -1;
  std::string err;  ///< stderr
};

/// Run `terracut <args>`; stdout is discarded, stderr captured through a file.
inline CommandResult runTerracut(const std::string& args, const fs::path& work) {
  const fs::path err = work / "stderr.txt";
  const std::string cmd = std::string("\"") + TERRACUT_BINARY + "\" " + args + " >/dev/null 2>\"" + err.string() + "\"";
  CommandResult r;
  const int status = std::system(cmd.c_str());
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.err = fs::exists(err) ? readText(err) : std::string();
  fs::remove(err);
  return r;
}

/// Every number in a JSON document is finite and nothing is null; `where` receives the first
/// offending path. nlohmann::json writes NaN and inf as `null`, so a null in a log is a
/// non-finite value that reached the writer.
inline bool allFinite(const nlohmann::json& j, std::string* where, const std::string& path = "") {
  if (j.is_null()) {
    *where = path + " (null)";
    return false;
  }
  if (j.is_number_float()) {
    if (!std::isfinite(j.get<double>())) {
      *where = path;
      return false;
    }
    return true;
  }
  if (j.is_object()) {
    for (auto it = j.begin(); it != j.end(); ++it)
      if (!allFinite(it.value(), where, path + "." + it.key())) return false;
  } else if (j.is_array()) {
    for (size_t i = 0; i < j.size(); ++i)
      if (!allFinite(j[i], where, path + "[" + std::to_string(i) + "]")) return false;
  }
  return true;
}

/// Entries of a folder whose name starts with `prefix`.
inline int countEntriesStartingWith(const fs::path& dir, const std::string& prefix) {
  int n = 0;
  if (!fs::exists(dir)) return 0;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.path().filename().string().rfind(prefix, 0) == 0) ++n;
  return n;
}

}  // namespace terracut::simtest
