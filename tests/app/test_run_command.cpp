// `terracut run` (docs/model.md section 9): the outputs and their schema, rerunning the resolved scene,
// determinism, and bad input leaving nothing behind. Runs the built binary.
#include <doctest/doctest.h>

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <set>
#include <utility>

#include "sim/sim_helpers.h"

using namespace terracut::simtest;
using nlohmann::json;

namespace {

/// A 3-element array of finite numbers.
bool isVec3(const json& v) {
  if (!v.is_array() || v.size() != 3) return false;
  for (const auto& x : v)
    if (!x.is_number() || !std::isfinite(x.get<double>())) return false;
  return true;
}

/// The docs/model.md section 9 schema of one forces.json step record; returns the first problem.
std::string checkStepSchema(const json& s) {
  for (const char* k : {"step", "t", "tool", "fee", "surcharge", "particles", "volume"})
    if (!s.contains(k)) return std::string("missing ") + k;
  if (!s["step"].is_number_integer()) return "step is not an integer";
  if (!s["t"].is_number()) return "t is not a number";
  for (const char* k : {"position", "velocity", "angular_velocity"})
    if (!s["tool"].contains(k) || !isVec3(s["tool"][k])) return std::string("tool.") + k + " is not a 3-vector";
  for (const char* k : {"force", "torque"})
    if (!s["fee"].contains(k) || !isVec3(s["fee"][k])) return std::string("fee.") + k + " is not a 3-vector";
  for (const char* k : {"normal", "tangential", "depth_mean", "rho_mean_deg", "alpha_mean_deg", "delta_eff_mean_deg"})
    if (!s["fee"].contains(k) || !s["fee"][k].is_number()) return std::string("fee.") + k + " is not a number";
  for (const char* k : {"slices_active", "slices_singular"})
    if (!s["fee"].contains(k) || !s["fee"][k].is_number_integer()) return std::string("fee.") + k + " is not an integer";
  if (!s["surcharge"].contains("Q_mean") || !s["surcharge"]["Q_mean"].is_number()) return "surcharge.Q_mean";
  if (!s["surcharge"].contains("force") || !isVec3(s["surcharge"]["force"])) return "surcharge.force";
  if (!s["particles"].contains("count") || !s["particles"]["count"].is_number_integer()) return "particles.count";
  if (!s["particles"].contains("tool_force") || !isVec3(s["particles"]["tool_force"])) return "particles.tool_force";
  for (const char* k : {"soil", "particles", "carried", "removed_total"})
    if (!s["volume"].contains(k) || !s["volume"][k].is_number()) return std::string("volume.") + k;
  if (s.contains("slices")) {
    if (!s["slices"].is_array()) return "slices is not an array";
    for (const auto& sl : s["slices"]) {
      for (const char* k : {"force", "application_point", "centre"})
        if (!sl.contains(k) || !isVec3(sl[k])) return std::string("slices[].") + k;
      for (const char* k : {"alpha_deg", "rho_deg", "depth", "beta_deg", "delta_eff_deg", "Q", "normal", "tangential"})
        if (!sl.contains(k) || !sl[k].is_number()) return std::string("slices[].") + k;
    }
  }
  return "";
}

/// terracut under a file size limit of `kib` KiB (bash's `ulimit -f`, 1024-byte blocks) with
/// SIGXFSZ ignored, so that a write past it fails with EFBIG ("File too large") as one on a
/// full disk fails with ENOSPC, at run time and not detectably before. stderr captured through
/// a pipe to `cat`, which the limit does not bind.
CommandResult runWithFileLimit(int kib, const std::string& args, const fs::path& work) {
  const fs::path err = work / "stderr.txt";
  const std::string cmd = "set -o pipefail; (ulimit -f " + std::to_string(kib) + "; trap '' XFSZ; exec \"" + TERRACUT_BINARY +
                          "\" " + args + " 2>&1 >/dev/null) | cat >\"" + err.string() + "\"";
  std::string quoted;
  for (char c : cmd) quoted += c == '\'' ? std::string("'\\''") : std::string(1, c);
  CommandResult r;
  const int status = std::system(("bash -c '" + quoted + "'").c_str());
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.err = fs::exists(err) ? readText(err) : std::string();
  fs::remove(err);
  return r;
}

/// Write the tiny scene (with `patch` merged in) and return its path.
fs::path writeScene(const fs::path& dir, const std::string& name, const json& patch = json::object()) {
  json scene = tinyCutScene();
  scene.merge_patch(patch);
  const fs::path p = dir / name;
  writeText(p, scene.dump(2));
  return p;
}

}  // namespace

TEST_CASE("terracut run writes forces, summary, resolved scene, timings and frames (docs/model.md section 9)") {
  const fs::path dir = scratchDir("run_outputs");
  // 10 steps, a 160x90 frame every 10 steps: frames 0 (the initial state) and 10.
  const fs::path scene = writeScene(dir, "scene.json", {{"render", {{"enabled", true}, {"width", 160}, {"height", 90}, {"every", 10}}}});
  const CommandResult r = runTerracut("run \"" + scene.string() + "\" --out \"" + (dir / "out").string() + "\" --slices --quiet", dir);
  REQUIRE_MESSAGE(r.code == 0, r.err);
  for (const char* f : {"forces.json", "summary.json", "scene.resolved.json", "timings.json"})
    CHECK_MESSAGE(fs::is_regular_file(dir / "out" / f), f);
  CHECK(fs::is_regular_file(dir / "out" / "frames" / "frame_00000.png"));
  CHECK(fs::is_regular_file(dir / "out" / "frames" / "frame_00001.png"));
  CHECK(countEntriesStartingWith(dir / "out" / "frames", "frame_") == 2);
  CHECK(countEntriesStartingWith(dir, ".out.partial-") == 0);

  const json forces = readJson(dir / "out" / "forces.json");
  REQUIRE(forces.contains("meta"));
  REQUIRE(forces["meta"].is_object());
  REQUIRE(forces.contains("steps"));
  REQUIRE(forces["steps"].size() == 10);
  for (size_t i = 0; i < forces["steps"].size(); ++i) {
    const json& s = forces["steps"][i];
    INFO("step record " << i);
    CHECK(checkStepSchema(s) == "");
    CHECK(s["step"].get<int>() == int(i) + 1);
    CHECK(s["t"].get<double>() == doctest::Approx(0.02 * double(i + 1)).scale(0).epsilon(1e-12));
    CHECK(s.contains("slices"));  // --slices
    // The plate cuts from the first step: 10 slices of 0.1 m over its 1 m width.
    CHECK(s["fee"]["slices_active"].get<int>() == 10);
  }
  // The tool moves 1 m/s along x for 0.2 s: the log is the script.
  CHECK(forces["steps"][9]["tool"]["position"][0].get<double>() == doctest::Approx(0.2).scale(0).epsilon(1e-9));

  std::string where;
  CHECK_MESSAGE(allFinite(forces, &where), "forces.json: " << where);
  const json summary = readJson(dir / "out" / "summary.json");
  CHECK_MESSAGE(allFinite(summary, &where), "summary.json: " << where);
  CHECK(summary["steps"].get<int>() == 10);
  CHECK(summary["volume"].contains("budget_relative_error"));
  CHECK(summary["particles"].contains("peak_count"));
  CHECK(summary.contains("phases"));
  const json timings = readJson(dir / "out" / "timings.json");
  CHECK_MESSAGE(allFinite(timings, &where), "timings.json: " << where);

  {  // scene.resolved.json reruns to a byte-identical forces.json
    const CommandResult r2 = runTerracut("run \"" + (dir / "out" / "scene.resolved.json").string() + "\" --out \"" +
                                             (dir / "out2").string() + "\" --slices --quiet --no-render",
                                         dir);
    REQUIRE_MESSAGE(r2.code == 0, r2.err);
    CHECK(readText(dir / "out" / "forces.json") == readText(dir / "out2" / "forces.json"));
    CHECK(readText(dir / "out" / "scene.resolved.json") == readText(dir / "out2" / "scene.resolved.json"));
    CHECK_FALSE(fs::exists(dir / "out2" / "frames"));  // --no-render
  }
  {  // a scene inside the folder the run replaces: refused (it was deleted with the old outputs)
    fs::copy_file(scene, dir / "out2" / "inside.json");
    const CommandResult r4 = runTerracut("run \"" + (dir / "out2" / "inside.json").string() + "\" --out \"" +
                                             (dir / "out2").string() + "\" --quiet --no-render",
                                         dir);
    CHECK(r4.code == 2);
    CHECK_MESSAGE(r4.err.find("lies inside --out") != std::string::npos, r4.err);
    CHECK(fs::is_regular_file(dir / "out2" / "inside.json"));
    CHECK(readText(dir / "out" / "forces.json") == readText(dir / "out2" / "forces.json"));  // out2 untouched
  }
  {  // render.enabled false writes no frames
    const CommandResult r3 = runTerracut("run \"" + scene.string() + "\" --out \"" + (dir / "out3").string() +
                                             "\" --quiet --set render.enabled=false",
                                         dir);
    REQUIRE_MESSAGE(r3.code == 0, r3.err);
    CHECK(fs::is_regular_file(dir / "out3" / "forces.json"));
    CHECK_FALSE(fs::exists(dir / "out3" / "frames"));
  }
  removeScratch(dir);
}

TEST_CASE("terracut run is deterministic across processes: byte-identical forces.json and PNG frames, particles on (docs/model.md section 1)") {
  const fs::path dir = scratchDir("run_determinism");
  // Small particles (V_p = 5.2e-4 m^3, about one per slice per step) so that hundreds of
  // Bullet bodies interact with the tool, the terrain and each other during the run.
  // Rendering on (160x90, every 5 steps: frames of steps 0, 5, 10, 15), so that two separate
  // processes, each with its own OSMesa context, must also write the same PNG bytes.
  const fs::path scene = writeScene(dir, "scene.json", {{"duration", 0.3}, {"particles", {{"enabled", true}, {"radius", 0.05}}},
                                                        {"render", {{"enabled", true}, {"width", 160}, {"height", 90}, {"every", 5}}}});
  for (const char* out : {"a", "b"}) {
    const CommandResult r = runTerracut("run \"" + scene.string() + "\" --out \"" + (dir / out).string() + "\" --slices --quiet", dir);
    REQUIRE_MESSAGE(r.code == 0, r.err);
  }
  const std::string a = readText(dir / "a" / "forces.json");
  CHECK(a == readText(dir / "b" / "forces.json"));
  REQUIRE(countEntriesStartingWith(dir / "a" / "frames", "frame_") == 4);
  CHECK(countEntriesStartingWith(dir / "b" / "frames", "frame_") == 4);
  for (const auto& e : fs::directory_iterator(dir / "a" / "frames")) {
    const std::string name = e.path().filename().string();
    INFO("frame " << name);
    const std::string png_a = readText(e.path());
    CHECK(png_a.size() > 1000);  // a real image, not an empty file
    CHECK(png_a == readText(dir / "b" / "frames" / name));
  }
  // The run must have exercised the particles, or the comparison proves little.
  const json forces = json::parse(a);
  CHECK(forces["steps"].back()["particles"]["count"].get<int>() > 50);
  double q_max = 0.0;
  for (const auto& s : forces["steps"]) q_max = std::max(q_max, s["surcharge"]["Q_mean"].get<double>());
  CHECK(q_max > 0.0);
  removeScratch(dir);
}

TEST_CASE("a scene moved 10^7 m from the world origin cuts and renders as it does at the origin") {
  // The tiny cut rendered 160 x 120 every 5 steps, and the same scene moved by S = 10^7 m in x
  // and y (grid, tool, camera). The model runs in double (a step of 1.9e-9 m at 10^7 m): the
  // forces agree to 1e-6. The frame is drawn in floats, whose step at 10^7 m is 1 m: meshed and
  // drawn in world coordinates the soil came out torn apart (9 % of flat_cut's pixels off at
  // 5 x 10^6 m); drawn relative to the soil mesh's origin (ChunkedMesher::positionOrigin, here
  // 9,999,360 m) the frames match those at the origin under terracut compare's default
  // tolerance (8 / 255 per channel, 1 % of the pixels).
  const fs::path dir = scratchDir("run_far_from_origin");
  const double S = 1e7;
  const json base = {{"render", {{"enabled", true}, {"width", 160}, {"height", 120}, {"every", 5},
                                 {"camera", {{"eye", {-1.5, -3.0, 2.0}}, {"target", {1.0, 0.0, -0.2}}}}}}};
  json far = base;
  far["grid"] = {{"min", {-1 + S, -1 + S, -1}}, {"max", {3.5 + S, 1 + S, 0.6}}};
  far["tool"] = {{"pose", {{"position", {S, S, -0.3}}}}};
  far["render"]["camera"] = {{"eye", {-1.5 + S, -3.0 + S, 2.0}}, {"target", {1.0 + S, S, -0.2}}};
  const fs::path near_scene = writeScene(dir, "near.json", base), far_scene = writeScene(dir, "far.json", far);
  for (const auto& [scene, out] : {std::pair{near_scene, "near"}, std::pair{far_scene, "far"}}) {
    const CommandResult r = runTerracut("run \"" + scene.string() + "\" --out \"" + (dir / out).string() + "\" --quiet", dir);
    REQUIRE_MESSAGE(r.code == 0, r.err);
  }
  const json a = readJson(dir / "near" / "forces.json"), b = readJson(dir / "far" / "forces.json");
  REQUIRE(a["steps"].size() == b["steps"].size());
  for (size_t k = 0; k < a["steps"].size(); ++k) {
    CAPTURE(k);
    for (int c = 0; c < 3; ++c) {
      const double fa = a["steps"][k]["fee"]["force"][c].get<double>(), fb = b["steps"][k]["fee"]["force"][c].get<double>();
      CHECK(std::abs(fa - fb) <= 1e-6 * std::abs(a["steps"][k]["fee"]["force"][0].get<double>()) + 1e-9);
    }
  }
  REQUIRE(countEntriesStartingWith(dir / "near" / "frames", "frame_") == 3);
  for (const auto& e : fs::directory_iterator(dir / "near" / "frames")) {
    const std::string name = e.path().filename().string();
    INFO("frame " << name);
    const CommandResult r = runTerracut("compare \"" + e.path().string() + "\" \"" + (dir / "far" / "frames" / name).string() + "\"", dir);
    CHECK(r.code == 0);
  }
  removeScratch(dir);
}

TEST_CASE("particles 10^7 m from the world origin load the wedges as they do at the origin") {
  // The tiny cut with particles (radius 0.05 m, 0.4 s), at the origin and moved by 10^7 m in x
  // and y. Bullet works in floats, 1 m apart at 10^7 m: simulated in world coordinates, no
  // particle rested on the wedge there (Q_mean 0 in every step, 3 particles lost, the FEE
  // force the bare 2.85 kN against 4.15 kN at the origin). Simulated relative to the soil
  // mesh's origin (SparseGrid::floatOrigin) they do. Particle runs are chaotic (the
  // moved grid rounds its spawn spots differently: 239 particles against 246), so the check is
  // on the wedges' load: the mean Q of the last five steps within 10 % (measured 1 %), the
  // force within the 3 % of the flat-ground tests (0.2 %), and no particle lost.
  const fs::path dir = scratchDir("run_far_particles");
  const double S = 1e7;
  const json base = {{"duration", 0.4}, {"particles", {{"enabled", true}, {"radius", 0.05}}}};
  json far = base;
  far["grid"] = {{"min", {-1 + S, -1 + S, -1}}, {"max", {3.5 + S, 1 + S, 0.6}}};
  far["tool"] = {{"pose", {{"position", {S, S, -0.3}}}}};
  const fs::path near_scene = writeScene(dir, "near.json", base), far_scene = writeScene(dir, "far.json", far);
  for (const auto& [scene, out] : {std::pair{near_scene, "near"}, std::pair{far_scene, "far"}}) {
    const CommandResult r = runTerracut("run \"" + scene.string() + "\" --out \"" + (dir / out).string() + "\" --quiet", dir);
    REQUIRE_MESSAGE(r.code == 0, r.err);
  }
  const json a = readJson(dir / "near" / "forces.json")["steps"], b = readJson(dir / "far" / "forces.json")["steps"];
  REQUIRE(a.size() == 20);
  REQUIRE(b.size() == 20);
  auto lastQ = [](const json& steps) {
    double q = 0.0;
    for (size_t k = steps.size() - 5; k < steps.size(); ++k) q += steps[k]["surcharge"]["Q_mean"].get<double>() / 5.0;
    return q;
  };
  const double qa = lastQ(a), qb = lastQ(b);
  REQUIRE(qa > 100.0);  // the particles do load the wedges at the origin
  CHECK(std::abs(qb - qa) <= 0.10 * qa);
  const double fa = a.back()["fee"]["force"][0].get<double>(), fb = b.back()["fee"]["force"][0].get<double>();
  CHECK(std::abs(fb - fa) <= 0.03 * std::abs(fa));
  CHECK(b.back()["particles"]["lost"].get<int>() == 0);
  removeScratch(dir);
}

TEST_CASE("terracut run rejects bad input, names the key, and leaves no output behind (docs/model.md section 9, 10)") {
  const fs::path dir = scratchDir("run_bad_input");
  const fs::path good = writeScene(dir, "good.json");
  struct Case {
    std::string what;
    std::string args;     ///< after "run"
    std::string needle;   ///< must appear in the message
  };
  json unknown = tinyCutScene();
  unknown["soil"]["gama"] = 17000;
  writeText(dir / "unknown_key.json", unknown.dump());
  json wrong_type = tinyCutScene();
  wrong_type["grid"]["dx"] = "fine";
  writeText(dir / "wrong_type.json", wrong_type.dump());
  json wrong_vec = tinyCutScene();
  wrong_vec["tool"]["pose"]["position"] = json::array({0, 0});
  writeText(dir / "wrong_vec.json", wrong_vec.dump());
  const std::string out = " --out \"" + (dir / "out").string() + "\" --quiet";
  const std::vector<Case> cases = {
      {"unknown key", "\"" + (dir / "unknown_key.json").string() + "\"" + out, "soil.gama: unknown key"},
      {"wrong type", "\"" + (dir / "wrong_type.json").string() + "\"" + out, "grid.dx: expected a number"},
      {"vector of the wrong length", "\"" + (dir / "wrong_vec.json").string() + "\"" + out, "tool.pose.position: expected an array of 3"},
      {"missing scene file", "\"" + (dir / "no_such_scene.json").string() + "\"" + out, "no_such_scene.json"},
      {"--set of a key that does not exist", "\"" + good.string() + "\"" + out + " --set soil.phi_degrees=30", "soil.phi_degrees"},
      {"--set of a value of the wrong type", "\"" + good.string() + "\"" + out + " --set dt=\\\"slow\\\"", "dt: expected a number"},
      {"unknown option", "\"" + good.string() + "\"" + out + " --frobnicate", "--frobnicate"},
  };
  for (const Case& c : cases) {
    INFO(c.what << ": terracut run " << c.args);
    const CommandResult r = runTerracut("run " + c.args, dir);
    CHECK(r.code != 0);
    CHECK_MESSAGE(r.err.find(c.needle) != std::string::npos, "stderr: " << r.err);
    CHECK_FALSE(fs::exists(dir / "out"));
    CHECK(countEntriesStartingWith(dir, ".out.partial-") == 0);
  }
  {
    // A failure after the run started (the outputs are staged, then --out turns out to be
    // a file): the staging folder is removed and the file is left as it was.
    writeText(dir / "occupied", "not a folder\n");
    const CommandResult r = runTerracut("run \"" + good.string() + "\" --out \"" + (dir / "occupied").string() + "\" --quiet", dir);
    CHECK(r.code != 0);
    CHECK_MESSAGE(r.err.find("occupied") != std::string::npos, "stderr: " << r.err);
    CHECK(readText(dir / "occupied") == "not a folder\n");
    CHECK(countEntriesStartingWith(dir, ".occupied.partial-") == 0);
  }
  {
    // An empty --out is bad input (exit 2) naming --out. checkInputsOutside's fs::absolute("")
    // threw first: exit 1, "filesystem error: cannot make absolute path: Invalid argument []".
    const CommandResult r = runTerracut("run \"" + good.string() + "\" --out \"\" --quiet", dir);
    CHECK(r.code == 2);
    CHECK_MESSAGE(r.err.find("--out: empty path; give the folder") != std::string::npos, "stderr: " << r.err);
    CHECK_MESSAGE(r.err.find("filesystem error") == std::string::npos, "stderr: " << r.err);
  }
  // The good scene does run (the failures above are the bad input, not the setup).
  const CommandResult ok = runTerracut("run \"" + good.string() + "\"" + out, dir);
  CHECK_MESSAGE(ok.code == 0, ok.err);
  CHECK(fs::is_regular_file(dir / "out" / "forces.json"));
  CHECK(countEntriesStartingWith(dir, ".out.partial-") == 0);
  removeScratch(dir);
}

TEST_CASE("terracut run: a closed reader of its progress does not kill it (SIGPIPE), its outputs are whole") {
  // `terracut run ... 2>&1 | head -1` died of SIGPIPE at the next progress line (status 141),
  // its staging folder left behind. Here stdout and stderr are a pipe whose reading end is
  // closed before the exec, so the first write fails (EPIPE) for certain.
  const fs::path dir = scratchDir("run_closed_pipe");
  const fs::path scene = writeScene(dir, "scene.json", {{"duration", 0.2}});
  const std::string out = (dir / "out").string(), scene_s = scene.string();
  int fds[2];
  REQUIRE(::pipe(fds) == 0);
  ::close(fds[0]);
  const pid_t pid = ::fork();
  REQUIRE(pid >= 0);
  if (pid == 0) {
    ::dup2(fds[1], 1);
    ::dup2(fds[1], 2);
    ::signal(SIGPIPE, SIG_DFL);  // as a shell starts it
    ::execl(TERRACUT_BINARY, TERRACUT_BINARY, "run", scene_s.c_str(), "--out", out.c_str(), "--no-render",
            static_cast<char*>(nullptr));
    ::_exit(127);
  }
  ::close(fds[1]);
  int status = 0;
  REQUIRE(::waitpid(pid, &status, 0) == pid);
  CHECK_MESSAGE(WIFEXITED(status), "killed by signal " << (WIFSIGNALED(status) ? WTERMSIG(status) : 0));
  if (WIFEXITED(status)) CHECK(WEXITSTATUS(status) == 0);
  for (const char* f : {"forces.json", "summary.json", "timings.json", "scene.resolved.json"})
    CHECK_MESSAGE(fs::exists(fs::path(out) / f), f);
  for (const auto& e : fs::directory_iterator(dir))
    CHECK_MESSAGE(e.path().filename().string().find(".partial-") == std::string::npos, e.path().string());
  removeScratch(dir);
}

TEST_CASE("terracut run: an output the file system does not take is a runtime failure (exit 1) with the OS's reason") {
  // A full disk exited 2 (bad input) with "cannot write .../forces.json" and no cause. Here the
  // file size limit stands in for it: 1 KiB stops scene.resolved.json (2 kB, the first
  // output after the marker), 8 KiB forces.json (some 150 kB for 100 steps).
  const fs::path dir = scratchDir("run_write_failure");
  const fs::path scene = writeScene(dir, "scene.json", {{"duration", 2.0}});
  const std::string out = " --out \"" + (dir / "out").string() + "\" --quiet";
  // 0 KiB stops the marker file, written while the staging folder is made (that folder was
  // left behind: the OutputDir's constructor threw, so its destructor did not run).
  for (const auto& [kib, file] :
       {std::pair{0, ".terracut-run"}, std::pair{1, "scene.resolved.json"}, std::pair{8, "forces.json"}}) {
    INFO("ulimit -f " << kib << ": " << std::string(file));
    const CommandResult r = runWithFileLimit(kib, "run \"" + scene.string() + "\"" + out, dir);
    CHECK_MESSAGE(r.code == 1, r.err);
    CHECK_MESSAGE(r.err.find("cannot write ") != std::string::npos, r.err);
    const bool names_file = r.err.find(std::string(file) + ": File too large") != std::string::npos ||  // the stream
                            r.err.find(std::string(file) + " (temporary") != std::string::npos;        // writeFileAtomic
    CHECK_MESSAGE(names_file, r.err);
    CHECK_MESSAGE(r.err.find("File too large; nothing was written to --out " + (dir / "out").string()) != std::string::npos,
                  r.err);
    CHECK_FALSE(fs::exists(dir / "out"));
    CHECK(countEntriesStartingWith(dir, ".out.partial-") == 0);
  }
  // Bad input stays exit 2 (a check of the setup: the limit is not what fails here).
  const CommandResult bad = runWithFileLimit(8, "run \"" + scene.string() + "\"" + out + " --set dt=-1", dir);
  CHECK_MESSAGE(bad.code == 2, bad.err);
  removeScratch(dir);
}
