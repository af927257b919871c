// Hostile but fair input to `terracut run` and `terracut fee` (issue 13's table): every case
// ends in a clear error (exit 2, the key, flag or file named) or a correct result, quickly
// and, outside sanitizer builds, under a 1 GB address-space limit (ulimit -v), and never
// leaves a half-written output folder.
#include <doctest/doctest.h>
#include <stb_image_write.h>

#include <csignal>
#include <thread>

#include "core/error.h"
#include "sim/memory_estimate.h"
#include "sim/sim_helpers.h"

using namespace terracut::simtest;
using nlohmann::json;

namespace {

#ifdef TERRACUT_SANITIZED
// ASan reserves terabytes of shadow address space: no ulimit -v there.
const std::string kLimit = "timeout 60 ";
#else
// 1 GB of address space and 60 s (the cases fail within a second; the bound only stops a
// regression from hanging the suite).
const std::string kLimit = "ulimit -v 1000000; timeout 60 ";
#endif

/// terracut under the limits; stderr captured.
CommandResult runLimited(const std::string& args, const fs::path& work) {
  const fs::path err = work / "stderr.txt";
  const std::string cmd = kLimit + "\"" + TERRACUT_BINARY + "\" " + args + " >/dev/null 2>\"" + err.string() + "\"";
  const std::string shell = "bash -c '" + [&] {
    std::string q;
    for (char c : cmd) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
    return q;
  }() + "'";
  CommandResult r;
  const int status = std::system(shell.c_str());
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.err = fs::exists(err) ? readText(err) : std::string();
  fs::remove(err);
  return r;
}

fs::path sceneWith(const fs::path& dir, const std::string& name, const json& patch) {
  json s = tinyCutScene();
  s.merge_patch(patch);
  const fs::path p = dir / name;
  writeText(p, s.dump(2));
  return p;
}

/// The tiny scene with its terrain object replaced whole (the plane's height gone with it).
fs::path sceneWithTerrain(const fs::path& dir, const std::string& name, const json& terrain) {
  json s = tinyCutScene();
  s["terrain"] = terrain;
  const fs::path p = dir / name;
  writeText(p, s.dump(2));
  return p;
}

std::string q(const fs::path& p) { return "\"" + p.string() + "\""; }

/// Exit 2, every needle in stderr, no output folder and no staging folder beside it.
void expectRefused(const CommandResult& r, const std::vector<std::string>& needles, const fs::path& dir,
                   const std::string& out = "out") {
  CHECK_MESSAGE(r.code == 2, "stderr: " << r.err);
  for (const std::string& n : needles) CHECK_MESSAGE(r.err.find(n) != std::string::npos, "want '" << n << "' in: " << r.err);
  CHECK(r.err.find("stoul") == std::string::npos);
  CHECK_FALSE(fs::exists(dir / out));
  CHECK(countEntriesStartingWith(dir, "." + out + ".partial-") == 0);
}

}  // namespace

TEST_CASE("hostile scenes: deep nesting, overflowing numbers, a folder as scene, absurd --set index") {
  const fs::path dir = scratchDir("hostile_parse");
  const std::string out = " --out " + q(dir / "out") + " --quiet";
  {  // 100,000 nested arrays used to overflow the stack in the error message's dump
    writeText(dir / "deep.json", "{\"grid\": " + std::string(100000, '[') + std::string(100000, ']') + "}");
    expectRefused(runLimited("run " + q(dir / "deep.json") + out, dir), {"deep.json", "line 1", "nesting deeper than 64"}, dir);
  }
  {  // 1e999: file, line, column and key
    writeText(dir / "overflow.json", "{\n  \"soil\": {\n    \"c\": 1e999\n  }\n}\n");
    expectRefused(runLimited("run " + q(dir / "overflow.json") + out, dir),
                  {"soil.c", "overflow.json", "line 3, column 10", "1e999"}, dir);
  }
  {  // a folder given as the scene
    fs::create_directories(dir / "a_folder");
    expectRefused(runLimited("run " + q(dir / "a_folder") + out, dir), {"a_folder", "is a directory"}, dir);
  }
  const fs::path good = sceneWith(dir, "good.json", json::object());
  {  // an absurd --set index names the index instead of printing std::stoul
    expectRefused(runLimited("run " + q(good) + out + " --set tool.motion.joints.99999999999999999999.pivot=[0,0,0]", dir),
                  {"99999999999999999999", "too large"}, dir);
  }
  {  // a --set value nested 50,000 deep (one argument may hold at most 128 kB)
    expectRefused(runLimited("run " + q(good) + out + " --set name=" + std::string(50000, '[') + std::string(50000, ']'), dir),
                  {"--set name", "nesting deeper than 64"}, dir);
  }
  removeScratch(dir);
}

TEST_CASE("hostile scenes: step counts, grid size, memory budget") {
  const fs::path dir = scratchDir("hostile_size");
  const std::string out = " --out " + q(dir / "out") + " --quiet";
  // dt 1e-10 over 1 s: 1e10 steps overflowed an int (ran 1 step, exit 0); dt 1e-9 grew the log
  // by 30 MB/s. Both exceed the documented cap of 10^7 steps.
  for (const char* dt : {"1e-10", "1e-9"}) {
    CAPTURE(dt);
    const fs::path s = sceneWith(dir, "dt.json", {{"dt", json::parse(dt)}, {"duration", 1.0}});
    expectRefused(runLimited("run " + q(s) + out, dir), {"dt", "at most 10000000 steps"}, dir);
  }
  {  // An empty --max-memory was taken as the default budget.
    const fs::path s = sceneWith(dir, "empty_budget.json", json::object());
    expectRefused(runLimited("run " + q(s) + out + " --max-memory ''", dir), {"--max-memory", "got ''"}, dir);
  }
  {  // --max-memory 1KB was refused ("unknown unit 'KB'") while MB, GB and TB were taken: now
     // the estimate's refusal, as for 1K. Every unit docs/hostile_input.md lists, and no other.
    const fs::path s = sceneWith(dir, "kb_budget.json", json::object());
    for (const char* size : {"1KB", "1K"}) {
      INFO("--max-memory " << size);
      const CommandResult r = runLimited("run " + q(s) + out + " --max-memory " + size, dir);
      expectRefused(r, {"more than --max-memory 1 KiB"}, dir);
      CHECK_MESSAGE(r.err.find("unknown unit") == std::string::npos, r.err);
    }
    const std::pair<const char*, double> sizes[] = {
        {"1000", 1000.0}, {"1000B", 1000.0}, {"0.5K", 512.0}, {"1k", 1024.0}, {"1K", 1024.0}, {"1kB", 1024.0},
        {"1KB", 1024.0}, {"1KiB", 1024.0}, {"3M", 3145728.0}, {"3MB", 3145728.0}, {"3MiB", 3145728.0},
        {"2G", 2147483648.0}, {"2GB", 2147483648.0}, {"2GiB", 2147483648.0}, {"1T", 1099511627776.0},
        {"1TB", 1099511627776.0}, {"1TiB", 1099511627776.0}};
    for (const auto& [text, bytes] : sizes) {
      INFO("parseBytes " << text);
      CHECK(terracut::parseBytes(text, "--max-memory") == bytes);
    }
    for (const char* text : {"1m", "1g", "1Kb", "1 K", "1KiBs", "K", "0K", "-1G"}) {
      INFO("parseBytes " << text);
      CHECK_THROWS_WITH_AS(terracut::parseBytes(text, "--max-memory"), doctest::Contains("--max-memory"), terracut::Error);
    }
    CHECK_THROWS_WITH_AS(terracut::parseBytes("1m", "--max-memory"), doctest::Contains(terracut::kByteUnits), terracut::Error);
    // The messages print sizes in the units parseBytes reads (powers of 1024): "--max-memory
    // 200M" was printed back as "210 MB" (decimal), a size the user never gave.
    const std::pair<const char*, const char*> printed[] = {
        {"200M", "200 MiB"}, {"1K", "1 KiB"}, {"1.5G", "1.5 GiB"}, {"2T", "2 TiB"}, {"512", "512 B"},
        {"999", "999 B"}, {"1000", "0.977 KiB"}, {"1023", "0.999 KiB"}, {"1000K", "0.977 MiB"}};
    for (const auto& [text, shown] : printed) {
      INFO("formatBytes(parseBytes(" << text << "))");
      CHECK(terracut::formatBytes(terracut::parseBytes(text, "--max-memory")) == shown);
    }
  }
  {  // 10^7 steps is within the cap; forces.json streams to disk, but the timing rows kept for
     // summary.json's medians are estimated at 256 B per step, 2.56 GB
    const fs::path s = sceneWith(dir, "long.json", {{"dt", 1e-5}, {"duration", 100.0}});
    expectRefused(runLimited("run " + q(s) + out + " --max-memory 1G", dir), {"--max-memory", "step timings", "dt, duration"}, dir);
  }
  {  // 2 x 10^5 particles of 2 mm: estimated at 288 MiB (1.5 kB each), accepted, and killed by
     // the kernel at 24 GB of resident memory. Measured per particle: 22-29 kB at r = 0.1 m,
     // 267 kB at 0.01 m, 208-330 kB at 2 mm; charged 3000 B m / r, at most 400 kB
     // (particleBytes).
    const fs::path s = sceneWith(dir, "tiny_particles.json",
                                 {{"particles", {{"enabled", true}, {"radius", 0.002}, {"max_count", 200000}}}});
    expectRefused(runLimited("run " + q(s) + out + " --max-memory 8G", dir),
                  {"--max-memory", "particles.max_count, particles.radius"}, dir);
    CHECK(terracut::particleBytes(0.1) == doctest::Approx(3.0e4));
    CHECK(terracut::particleBytes(0.01) == doctest::Approx(3.0e5));
    CHECK(terracut::particleBytes(0.002) == terracut::kMaxParticleBytes);
    CHECK(terracut::particleBytes(10.0) == terracut::kMinParticleBytes);  // a 10 m sphere: the body itself
  }
  {  // dx 0.001 over 100 m x 100 m: 10^10 vertices passed the block guard, then std::bad_alloc
    const fs::path s = sceneWith(dir, "huge_grid.json", {{"grid", {{"dx", 0.001}, {"min", {-50, -50, -1}}, {"max", {50, 50, 0.5}}}}});
    expectRefused(runLimited("run " + q(s) + out + " --max-memory 1G", dir), {"grid.dx", "grid (", "TiB", "more than --max-memory 1 GiB"}, dir);
  }
  {  // dx 1e300: "null" volumes; now refused by the magnitude limit
    const fs::path s = sceneWith(dir, "dx.json", {{"grid", {{"dx", 1e300}}}});
    expectRefused(runLimited("run " + q(s) + out, dir), {"grid.dx", "1e12"}, dir);
    const fs::path s2 = sceneWith(dir, "dx2.json", {{"grid", {{"dx", 100.0}}}});
    expectRefused(runLimited("run " + q(s2) + out, dir), {"grid.dx", "larger than the grid's extent"}, dir);
  }
  {  // angular velocity 1e160 rad/s: a null quaternion in the log
    const fs::path s = sceneWith(dir, "omega.json", {{"tool", {{"motion", {{"angular_velocity", {0, 1e160, 0}}}}}}});
    expectRefused(runLimited("run " + q(s) + out, dir), {"tool.motion.angular_velocity"}, dir);
  }
  {  // soil.c 1.7e308 with a huge k_sing: the overflowing force was replaced by 0
    const fs::path s = sceneWith(dir, "c.json", {{"soil", {{"c", 1.7e308}, {"k_sing", 1e300}}}});
    expectRefused(runLimited("run " + q(s) + out, dir), {"soil."}, dir);
  }
  {  // render.width 16384 was documented as allowed and refused by the renderer
    const fs::path s = sceneWith(dir, "wide.json", {{"render", {{"enabled", true}, {"width", 16384}}}});
    expectRefused(runLimited("run " + q(s) + out, dir), {"render.width", "4096"}, dir);
  }
  {  // slices: a 1 m plate cut into 10^7 slices
    const fs::path s = sceneWith(dir, "slices.json", {{"cutting", {{"slice_width", 1e-7}}}});
    expectRefused(runLimited("run " + q(s) + out, dir), {"cutting.slice_width", "100000 slices"}, dir);
  }
  {  // the largest inputs still allowed give finite numbers everywhere (a correct result)
    const fs::path s = sceneWith(dir, "strong.json", {{"soil", {{"c", 1e12}, {"ca", 1e12}, {"k_sing", 1e12}}}, {"duration", 0.06}});
    const CommandResult r = runLimited("run " + q(s) + out, dir);
    REQUIRE_MESSAGE(r.code == 0, r.err);
    std::string where;
    CHECK_MESSAGE(allFinite(readJson(dir / "out" / "forces.json"), &where), where);
    CHECK(readJson(dir / "out" / "forces.json")["steps"][0]["fee"]["force"][0].get<double>() != 0.0);
    fs::remove_all(dir / "out");
  }
  removeScratch(dir);
}

TEST_CASE("hostile extents and files: a plate 3e8 m long, a scene of null, a scene inside --out") {
  const fs::path dir = scratchDir("hostile_extent");
  const std::string out = " --out " + q(dir / "out") + " --quiet";
  {  // The carve's index range of a tool 3e9 cells long overflowed int: no vertex was carved,
     // the force was 0 (exit 0). Now it cuts as the 1 m plate does (the rest is above the grid).
    const fs::path s = sceneWith(dir, "long.json", {{"tool", {{"shape", {{"length", 3e8}}}}}});
    const CommandResult r = runLimited("run " + q(s) + out, dir);
    REQUIRE_MESSAGE(r.code == 0, r.err);
    const json long_plate = readJson(dir / "out" / "forces.json");
    const fs::path s1 = sceneWith(dir, "short.json", json::object());
    const CommandResult r1 = runLimited("run " + q(s1) + " --out " + q(dir / "short") + " --quiet", dir);
    REQUIRE_MESSAGE(r1.code == 0, r1.err);
    const json plate = readJson(dir / "short" / "forces.json");
    CHECK(plate["steps"].back()["volume"]["removed_total"].get<double>() > 0.05);
    CHECK(long_plate["steps"].back()["volume"]["removed_total"] == plate["steps"].back()["volume"]["removed_total"]);
    CHECK(long_plate["steps"].back()["fee"]["normal"] == plate["steps"].back()["fee"]["normal"]);
    fs::remove_all(dir / "out");
  }
  {  // A file holding just null ran the default scene (100 steps, exit 0).
    writeText(dir / "null.json", "null\n");
    expectRefused(runLimited("run " + q(dir / "null.json") + out, dir), {"must hold a JSON object, got null"}, dir);
  }
  removeScratch(dir);
}

TEST_CASE("hostile assets: a PGM that claims 20000 x 20000, a terrain box without its top, an inside-out tool") {
  const fs::path dir = scratchDir("hostile_assets");
  const std::string out = " --out " + q(dir / "out") + " --quiet";
  {  // the header alone allocated 3.2 GB before "data truncated"
    writeText(dir / "big.pgm", "P5\n20000 20000\n255\n");
    const fs::path s = sceneWithTerrain(dir, "pgm.json", {{"type", "heightmap"}, {"path", "big.pgm"}});
    expectRefused(runLimited("run " + q(s) + out, dir), {"big.pgm", "truncated", "20000 x 20000"}, dir);
  }
  // A unit cube [0,1]^3 around the origin's column, outward (counter-clockwise from outside).
  const std::string cube_v = "v -2 -2 -1\nv 4 -2 -1\nv 4 2 -1\nv -2 2 -1\nv -2 -2 0\nv 4 -2 0\nv 4 2 0\nv -2 2 0\n";
  const std::string bottom = "f 1 4 3 2\n", top = "f 5 6 7 8\n";
  const std::string sides = "f 1 2 6 5\nf 2 3 7 6\nf 3 4 8 7\nf 4 1 5 8\n";
  {  // terrain: the box without its top faces was accepted (1.5x the soil)
    writeText(dir / "open_box.obj", cube_v + bottom + sides);
    const fs::path s = sceneWithTerrain(dir, "open_box.json", {{"type", "mesh"}, {"path", "open_box.obj"}});
    expectRefused(runLimited("run " + q(s) + out, dir), {"open_box.obj", "sheet facing up"}, dir);
    // The closed box is a valid solid terrain.
    writeText(dir / "open_box.obj", cube_v + bottom + sides + top);
    const CommandResult ok = runLimited("run " + q(s) + out, dir);
    CHECK_MESSAGE(ok.code == 0, ok.err);
    fs::remove_all(dir / "out");
  }
  {  // tool: an inside-out box carved 3.6x the volume
    const std::string v = "v -0.5 0 -0.05\nv 0.5 0 -0.05\nv 0.5 1 -0.05\nv -0.5 1 -0.05\n"
                          "v -0.5 0 0\nv 0.5 0 0\nv 0.5 1 0\nv -0.5 1 0\n";
    // Reversed winding of every face.
    writeText(dir / "inverted.obj", v + "f 2 3 4 1\nf 8 7 6 5\nf 5 6 2 1\nf 6 7 3 2\nf 7 8 4 3\nf 8 5 1 4\n");
    const fs::path s = sceneWith(dir, "inverted.json", {{"tool", {{"shape", {{"type", "mesh"}, {"path", "inverted.obj"}}}}}});
    json doc = readJson(s);
    for (const char* k : {"width", "length", "thickness"}) doc["tool"]["shape"].erase(k);
    writeText(s, doc.dump());
    expectRefused(runLimited("run " + q(s) + out, dir), {"inverted.obj", "inside out"}, dir);
  }
  removeScratch(dir);
}

TEST_CASE("hostile assets: a heightmap or mesh too large for --max-memory is refused before it is loaded") {
  // Until the estimate counted the terrain's and the tool's assets, a 389 kB PNG of 20000 x
  // 20000 black pixels (within the loader's bound of 1100 pixels per file byte) took 14.6 GB
  // and 53 s to load (docs/hostile_input.md). Smaller here: the same path, a smaller budget.
  const fs::path dir = scratchDir("hostile_asset_memory");
  const std::string out = " --out " + q(dir / "out") + " --quiet --max-memory 200M";
  {  // 3000 x 3000 pixels: 9e6 x 40 B = 3.6e8 B = 343 MiB
    const int n = 3000;
    std::vector<unsigned char> px(size_t(n) * n, 0);
    REQUIRE(stbi_write_png((dir / "flat.png").c_str(), n, n, 1, px.data(), n) != 0);
    MESSAGE("flat.png: " << fs::file_size(dir / "flat.png") << " bytes");
    const fs::path s = sceneWithTerrain(
        dir, "png.json", {{"type", "heightmap"}, {"path", "flat.png"}, {"size", {10, 10}}, {"height_range", {-0.5, 0.0}}});
    expectRefused(runLimited("run " + q(s) + out, dir), {"terrain heightmap flat.png (terrain.path): 343 MiB", "--max-memory"}, dir);
    // Within the budget it runs.
    const CommandResult ok = runLimited("run " + q(s) + " --out " + q(dir / "out") + " --quiet --max-memory 2G", dir);
    CHECK_MESSAGE(ok.code == 0, ok.err);
    fs::remove_all(dir / "out");
  }
  {  // one face of 1e6 corners on one line (2 MB): 1e6 triangles, 400 MB
    std::string fan = "v -9 -9 -1\nv 9 -9 -1\nv 0 9 -1\nf";
    for (int i = 0; i < 500000; ++i) fan += " 1 2";
    writeText(dir / "fan.obj", fan + " 3\n");
    const fs::path s = sceneWithTerrain(dir, "fan.json", {{"type", "mesh"}, {"path", "fan.obj"}});
    expectRefused(runLimited("run " + q(s) + out, dir), {"terrain mesh fan.obj (terrain.path)", "--max-memory"}, dir);
  }
  removeScratch(dir);
}

TEST_CASE("outputs cannot half-exist: --out checked first, replaced whole, --overwrite, stale staging") {
  const fs::path dir = scratchDir("hostile_out");
  // A long run (2000 steps): a check made only after the run would take far longer than the
  // limit of runLimited.
  const fs::path slow = sceneWith(dir, "slow.json", {{"duration", 40.0}});
  const fs::path good = sceneWith(dir, "good.json", json::object());
  {  // --out an existing file
    writeText(dir / "file", "keep\n");
    const CommandResult r = runLimited("run " + q(slow) + " --quiet --out " + q(dir / "file"), dir);
    CHECK(r.code == 2);
    CHECK_MESSAGE(r.err.find("is not a folder") != std::string::npos, r.err);
    CHECK(readText(dir / "file") == "keep\n");
    CHECK(countEntriesStartingWith(dir, ".file.partial-") == 0);
  }
  {  // --out below a file: the folder cannot be created
    const CommandResult r = runLimited("run " + q(slow) + " --quiet --out " + q(dir / "file" / "sub"), dir);
    CHECK(r.code == 2);
    CHECK_MESSAGE(r.err.find("file") != std::string::npos, r.err);
  }
  {  // --out holding a folder named timings.json: refused (not ours) before the run ...
    fs::create_directories(dir / "foreign" / "timings.json");
    writeText(dir / "foreign" / "notes.txt", "mine\n");
    const CommandResult r = runLimited("run " + q(slow) + " --quiet --out " + q(dir / "foreign"), dir);
    CHECK(r.code == 2);
    CHECK_MESSAGE(r.err.find("--overwrite") != std::string::npos, r.err);
    CHECK(fs::is_directory(dir / "foreign" / "timings.json"));
    CHECK(readText(dir / "foreign" / "notes.txt") == "mine\n");
    // ... and replaced whole with --overwrite: no mix of old and new.
    const CommandResult w = runLimited("run " + q(good) + " --quiet --overwrite --out " + q(dir / "foreign"), dir);
    REQUIRE_MESSAGE(w.code == 0, w.err);
    CHECK(fs::is_regular_file(dir / "foreign" / "timings.json"));
    CHECK_FALSE(fs::exists(dir / "foreign" / "notes.txt"));
    CHECK(countEntriesStartingWith(dir, ".foreign.") == 0);
  }
  {  // a rerun with --no-render into a run folder with frames: the old frames go
    const fs::path framed = sceneWith(dir, "framed.json", {{"render", {{"enabled", true}, {"width", 64}, {"height", 48}, {"every", 5}}}});
    const CommandResult a = runLimited("run " + q(framed) + " --quiet --out " + q(dir / "run"), dir);
    REQUIRE_MESSAGE(a.code == 0, a.err);
    REQUIRE(fs::exists(dir / "run" / "frames"));
    // A stale staging folder of a killed run (pid beyond pid_max: that process is gone).
    fs::create_directories(dir / ".run.partial-2147483646" / "frames");
    const CommandResult b = runLimited("run " + q(framed) + " --quiet --no-render --out " + q(dir / "run"), dir);
    REQUIRE_MESSAGE(b.code == 0, b.err);
    CHECK(fs::is_regular_file(dir / "run" / "forces.json"));
    CHECK_FALSE(fs::exists(dir / "run" / "frames"));
    CHECK(countEntriesStartingWith(dir, ".run.") == 0);
  }
  removeScratch(dir);
}

TEST_CASE("SIGTERM and SIGINT leave --out untouched and no staging folder") {
  const fs::path dir = scratchDir("hostile_signal");
  const fs::path slow = sceneWith(dir, "slow.json", {{"duration", 400.0}});
  for (const int sig : {SIGTERM, SIGINT}) {
    CAPTURE(sig);
    fs::create_directories(dir / "out");
    writeText(dir / "out" / "forces.json", "old\n");
    writeText(dir / "out" / "summary.json", "old\n");
    // Start the run, wait until its staging folder exists, then signal it.
    const std::string script = "\"" + std::string(TERRACUT_BINARY) + "\" run " + q(slow) + " --quiet --out " +
                               q(dir / "out") + " 2>" + q(dir / "err.txt") + " & pid=$!; for i in $(seq 600); do " +
                               "ls -a " + q(dir) + " | grep -q '^\\.out\\.partial-' && break; sleep 0.05; done; " +
                               "kill -" + std::to_string(sig) + " $pid; wait $pid; echo $? > " + q(dir / "code.txt");
    writeText(dir / "script.sh", script + "\n");
    REQUIRE(std::system(("bash " + q(dir / "script.sh")).c_str()) == 0);
    const int code = std::stoi(readText(dir / "code.txt"));
    CHECK_MESSAGE(code == 128 + sig, readText(dir / "err.txt"));
    CHECK(readText(dir / "out" / "forces.json") == "old\n");
    CHECK(countEntriesStartingWith(dir, ".out.") == 0);
    fs::remove_all(dir / "out");
  }
  removeScratch(dir);
}

TEST_CASE("terracut fee: every output finite or exit 2 naming the flag") {
  const fs::path dir = scratchDir("hostile_fee");
  struct Bad {
    const char* args;
    const char* needle;
  };
  for (const Bad& b : {Bad{"--rho_deg 60 --depth 1e303", "--depth"}, Bad{"--rho_deg 60 --depth 1 --c 1.7e308", "--c"},
                       Bad{"--rho_deg 60 --depth 1 --k_sing inf", "--k_sing"}, Bad{"--rho_deg nan --depth 1", "--rho_deg"},
                       Bad{"--rho_deg 60 --depth 1 --phi_deg 90", "--phi_deg"}, Bad{"--rho_deg 180 --depth 1", "--rho_deg"}}) {
    CAPTURE(b.args);
    const CommandResult r = runLimited(std::string("fee ") + b.args, dir);
    CHECK(r.code == 2);
    CHECK_MESSAGE(r.err.find(b.needle) != std::string::npos, r.err);
  }
  // The largest allowed inputs: finite output.
  const std::string cmd = "\"" + std::string(TERRACUT_BINARY) + "\" fee --rho_deg 60 --depth 1e4 --c 1e12 --ca 1e12 "
                          "--gamma 1e12 --Q 1e12 --k_sing 1e12 --v_bw -1 > " + q(dir / "fee.json");
  REQUIRE(std::system(cmd.c_str()) == 0);
  std::string where;
  CHECK_MESSAGE(allFinite(readJson(dir / "fee.json"), &where), where);
  removeScratch(dir);
}
