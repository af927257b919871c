// `terracut compare` (the command line; the comparison itself is tested in
// tests/render/test_compare.cpp): exit codes 0 match, 1 mismatch, 2 bad input.
#include <doctest/doctest.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "core/error.h"
#include "render/image.h"

namespace fs = std::filesystem;
using namespace terracut;

namespace {

fs::path scratchDir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() /
                     ("terracut_test_compare_cli_" + std::to_string(::getpid()) + "_" + name);
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

/// Run the terracut binary; returns its exit code and stores stdout (and stderr into `err`).
int runTerracut(const std::string& args, std::string* out, std::string* err = nullptr) {
  const fs::path log = fs::temp_directory_path() /
                       ("terracut_test_compare_cli_" + std::to_string(::getpid()) + ".out");
  const fs::path elog = fs::temp_directory_path() /
                        ("terracut_test_compare_cli_" + std::to_string(::getpid()) + ".err");
  const std::string cmd = std::string("'") + TERRACUT_BINARY + "' " + args + " > '" +
                          log.string() + "' 2>'" + elog.string() + "'";
  const int status = std::system(cmd.c_str());
  if (out) *out = slurp(log);
  if (err) *err = slurp(elog);
  fs::remove(log);
  fs::remove(elog);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

}  // namespace

TEST_CASE("compare: the terracut compare command and its exit codes") {
  const fs::path dir = scratchDir("cli");
  const std::string a = (dir / "a.png").string(), b = (dir / "b.png").string();
  const std::string c = (dir / "c.png").string(), d = (dir / "d.png").string();
  Image ia(20, 10, 100, 100, 100);
  Image ib = ia;
  ib.pixel(0, 0)[0] = 150;  // 3 of 200 pixels differ by 50: fraction 0.015
  ib.pixel(1, 0)[0] = 150;
  ib.pixel(2, 0)[0] = 150;
  writePng(a, ia);
  writePng(b, ib);
  writePng(c, Image(10, 10));

  std::string out;
  CHECK(runTerracut("compare '" + a + "' '" + a + "'", &out) == 0);
  CHECK(nlohmann::json::parse(out)["match"] == true);

  CHECK(runTerracut("compare '" + a + "' '" + b + "' --diff '" + d + "'", &out) == 1);
  auto j = nlohmann::json::parse(out);
  CHECK(j["max_diff"] == 50);
  CHECK(j["differing_fraction"].get<double>() == doctest::Approx(0.015).scale(0).epsilon(1e-12));
  CHECK(j["match"] == false);
  REQUIRE(fs::exists(d));
  CHECK(readPng(d).pixel(0, 0)[0] == 200);

  CHECK(runTerracut("compare '" + a + "' '" + b + "' --max-fraction 0.02", &out) == 0);
  CHECK(runTerracut("compare '" + a + "' '" + b + "' --tol 50", &out) == 0);
  CHECK(runTerracut("compare '" + a + "' '" + c + "'", &out) == 1);  // size mismatch
  CHECK(nlohmann::json::parse(out)["size_mismatch"] == true);
  CHECK(runTerracut("compare '" + a + "' '" + (dir / "missing.png").string() + "'", &out) == 2);
  // A truncated PNG: exit 2, and the error gives a reason (stb's own is empty for it).
  {
    std::ifstream in(a, std::ios::binary);
    std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    std::ofstream(dir / "truncated.png", std::ios::binary) << bytes.substr(0, 30);
  }
  CHECK(runTerracut("compare '" + a + "' '" + (dir / "truncated.png").string() + "'", &out) == 2);
  try {
    (void)readPng((dir / "truncated.png").string());
    FAIL("a truncated PNG was read");
  } catch (const terracut::Error& e) {
    const std::string what = e.what();
    CHECK(what.find("truncated.png") != std::string::npos);
    CHECK(what.substr(what.size() - 2) != ": ");  // a reason follows the colon
  }
  CHECK(runTerracut("compare '" + a + "'", &out) == 2);
  CHECK(runTerracut("compare '" + a + "' '" + b + "' --tol x", &out) == 2);
  CHECK(runTerracut("compare '" + a + "' '" + b + "' --bogus 1", &out) == 2);
  fs::remove_all(dir);
}

TEST_CASE("compare: an opaque PNG and the same colours fully transparent do not match (exit 1)") {
  const fs::path dir = scratchDir("alpha");
  const std::string a = (dir / "opaque.png").string(), b = (dir / "clear.png").string();
  const Image opaque(6, 4, 200, 20, 20);
  Image clear = opaque;
  clear.alpha.assign(24, 0);
  writePng(a, opaque);
  writePng(b, clear);
  std::string out;
  CHECK(runTerracut("compare '" + a + "' '" + b + "'", &out) == 1);
  const auto j = nlohmann::json::parse(out);
  CHECK(j["max_diff"] == 255);
  CHECK(j["differing_fraction"] == 1.0);
  CHECK(j["match"] == false);
  // Either against itself: a match.
  CHECK(runTerracut("compare '" + b + "' '" + b + "'", &out) == 0);
  fs::remove_all(dir);
}

TEST_CASE("compare: two folders compare their frames pair by pair by name (a run folder's frames/), one JSON line") {
  const fs::path dir = scratchDir("folders");
  const fs::path a = dir / "run_a", fa = a / "frames", b = dir / "ref_b";
  fs::create_directories(fa);
  fs::create_directories(b);
  const Image grey(12, 8, 100, 100, 100);
  Image moved = grey;
  for (int x = 0; x < 12; ++x) moved.pixel(x, 0)[1] = 140;  // 12 of 96 pixels differ by 40
  for (int i = 0; i < 3; ++i) writePng((fa / ("frame_0000" + std::to_string(i) + ".png")).string(), grey);
  writePng((b / "frame_00000.png").string(), grey);
  writePng((b / "frame_00001.png").string(), moved);
  writePng((b / "frame_00003.png").string(), grey);
  std::ofstream(b / "notes.txt") << "not a frame\n";  // only PNGs are compared
  std::string out, err;
  const fs::path diff = dir / "diff";
  CHECK(runTerracut("compare '" + a.string() + "' '" + b.string() + "' --diff '" + diff.string() + "'", &out, &err) == 1);
  const auto j = nlohmann::json::parse(out);
  CHECK(j["frames_a"] == 3);
  CHECK(j["frames_b"] == 3);
  CHECK(j["compared"] == 2);
  CHECK(j["matching"] == 1);
  CHECK(j["max_diff"] == 40);
  CHECK(j["max_diff_frame"] == "frame_00001.png");
  CHECK(j["differing_fraction_max"].get<double>() == doctest::Approx(12.0 / 96.0).scale(0).epsilon(1e-12));
  REQUIRE(j["mismatching"].size() == 1);
  CHECK(j["mismatching"][0]["name"] == "frame_00001.png");
  CHECK(j["only_in_a"] == nlohmann::json::array({"frame_00002.png"}));
  CHECK(j["only_in_b"] == nlohmann::json::array({"frame_00003.png"}));
  CHECK(j["match"] == false);
  CHECK_MESSAGE(err.find("1 of 2 frame pairs match") != std::string::npos, err);
  // The difference image of the differing pair only: |40| x 4 = 160 in the top row's green.
  REQUIRE(fs::exists(diff / "frame_00001.png"));
  CHECK_FALSE(fs::exists(diff / "frame_00000.png"));
  CHECK(readPng((diff / "frame_00001.png").string()).pixel(3, 0)[1] == 160);
  // A folder against itself, and the tolerance that takes the change: a match, exit 0.
  CHECK(runTerracut("compare '" + a.string() + "' '" + a.string() + "'", &out) == 0);
  CHECK(nlohmann::json::parse(out)["compared"] == 3);
  fs::remove(b / "frame_00003.png");
  writePng((b / "frame_00002.png").string(), grey);
  CHECK(runTerracut("compare '" + fa.string() + "' '" + b.string() + "' --max-fraction 0.2", &out) == 0);
  // The same --diff folder again: an earlier compare's, its old images replaced (none differ now).
  CHECK(runTerracut("compare '" + a.string() + "' '" + b.string() + "' --tol 40 --diff '" + diff.string() + "'", &out) == 0);
  CHECK_FALSE(fs::exists(diff / "frame_00001.png"));
  // Bad usage, exit 2, nothing written: a folder and a file; --diff a compared folder, a file,
  // or a folder of other files; two folders without a PNG.
  CHECK(runTerracut("compare '" + a.string() + "' '" + (b / "frame_00000.png").string() + "'", &out, &err) == 2);
  CHECK_MESSAGE(err.find("cannot compare a folder with a file") != std::string::npos, err);
  CHECK(runTerracut("compare '" + a.string() + "' '" + b.string() + "' --diff '" + fa.string() + "'", &out, &err) == 2);
  CHECK_MESSAGE(err.find("is a folder being compared") != std::string::npos, err);
  CHECK(runTerracut("compare '" + a.string() + "' '" + b.string() + "' --diff '" + (b / "notes.txt").string() + "'", &out, &err) == 2);
  CHECK(runTerracut("compare '" + a.string() + "' '" + b.string() + "' --diff '" + b.string() + "'", &out, &err) == 2);
  const fs::path other = dir / "other";
  fs::create_directories(other);
  std::ofstream(other / "keep.png") << "x";
  CHECK(runTerracut("compare '" + a.string() + "' '" + b.string() + "' --diff '" + other.string() + "'", &out, &err) == 2);
  CHECK_MESSAGE(err.find("not written by terracut compare") != std::string::npos, err);
  CHECK(fs::exists(other / "keep.png"));
  const fs::path empty = dir / "empty";
  fs::create_directories(empty);
  CHECK(runTerracut("compare '" + empty.string() + "' '" + empty.string() + "'", &out, &err) == 2);
  CHECK_MESSAGE(err.find("nothing to compare") != std::string::npos, err);
  // A frame that cannot be read: exit 2 naming it.
  std::ofstream(b / "frame_00000.png", std::ios::trunc) << "not a png";
  CHECK(runTerracut("compare '" + a.string() + "' '" + b.string() + "'", &out, &err) == 2);
  CHECK_MESSAGE(err.find("frame_00000.png") != std::string::npos, err);
  fs::remove_all(dir);
}

TEST_CASE("compare: a folder beside a file, or a device given as an image, is named as such (exit 2)") {
  // A folder read as a stream has a huge size: the message was "larger than 1 GiB".
  const fs::path dir = scratchDir("not_a_file");
  const std::string a = (dir / "a.png").string();
  writePng(a, Image(4, 4));
  fs::create_directories(dir / "adir");
  const std::string adir = (dir / "adir").string();
  struct Case {
    std::string args, needle;
  };
  const Case cases[] = {
      // A folder beside a file: two folders compare frame sequences, a folder and a file neither.
      {"'" + a + "' '" + adir + "'", "cannot compare a folder with a file: '" + adir + "' is a folder"},
      {"'" + adir + "' '" + a + "'", "cannot compare a folder with a file: '" + adir + "' is a folder"},
      {"'" + a + "' .", "cannot compare a folder with a file: '.' is a folder"},
      {"/dev/null '" + a + "'", "cannot read image '/dev/null': is not a regular file (a device, pipe or socket)"},
      {"'" + a + "' '" + (dir / "missing.png").string() + "'", "cannot open the file (No such file or directory)"},
  };
  for (const Case& c : cases) {
    INFO("terracut compare " << c.args);
    std::string out, err;
    CHECK(runTerracut("compare " + c.args, &out, &err) == 2);
    CHECK_MESSAGE(err.find(c.needle) != std::string::npos, "stderr: " << err);
    CHECK_MESSAGE(err.find("1 GiB") == std::string::npos, "stderr: " << err);
  }
  fs::remove_all(dir);
}

TEST_CASE("compare: a PNG cut short is named truncated, with the chunk where it ends (exit 2)") {
  // stb_image's reason was a fragment of the chunk it stopped in ("IDA") or a wrong one
  // ("1/2/4/8/16-bit only" for a file cut inside its IHDR).
  const fs::path dir = scratchDir("truncated");
  const std::string a = (dir / "a.png").string();
  writePng(a, Image(20, 10, 100, 150, 200));
  const std::string bytes = slurp(a);
  REQUIRE(bytes.size() > 60);
  REQUIRE(bytes.compare(bytes.size() - 12, 8, std::string("\0\0\0\0IEND", 8)) == 0);
  struct Case {
    size_t size;
    std::string needle;
  };
  const Case cases[] = {
      {20, "truncated: its IHDR chunk at byte 8 needs 25 bytes, the file ends 12 bytes into it"},
      {37, "truncated: the file ends 4 bytes into the chunk header at byte 33"},
      {50, "truncated: its IDAT chunk at byte 33 needs "},
      {bytes.size() - 12, "truncated: the file ends at byte " + std::to_string(bytes.size() - 12) + ", before its IEND chunk"},
  };
  for (const Case& c : cases) {
    const std::string cut = (dir / ("cut" + std::to_string(c.size) + ".png")).string();
    std::ofstream(cut, std::ios::binary) << bytes.substr(0, c.size);
    INFO("a PNG of " << bytes.size() << " bytes cut to " << c.size);
    std::string out, err;
    CHECK(runTerracut("compare '" + a + "' '" + cut + "'", &out, &err) == 2);
    CHECK_MESSAGE(err.find("cannot read image '" + cut + "': " + c.needle) != std::string::npos, "stderr: " << err);
  }
  fs::remove_all(dir);
}

TEST_CASE("compare: a --diff path that is an input, a folder, a link, a pipe or in a missing folder is refused before anything is written (exit 2)") {
  // `compare A.png B.png --diff A.png` replaced A with the difference image.
  const fs::path dir = scratchDir("diff_path");
  const std::string a = (dir / "A.png").string(), b = (dir / "B.png").string();
  Image ib(6, 4, 10, 20, 30);
  ib.pixel(1, 1)[2] = 200;
  writePng(a, Image(6, 4, 10, 20, 30));
  writePng(b, ib);
  const std::string bytes_a = slurp(a), bytes_b = slurp(b);
  fs::create_directories(dir / "sub");
  fs::create_symlink(dir / "A.png", dir / "link_to_a.png");
  fs::create_directories(dir / "a_folder");
  writePng((dir / "other.png").string(), Image(6, 4, 1, 2, 3));
  fs::create_symlink(dir / "other.png", dir / "link_to_other.png");
  fs::create_symlink(dir / "nowhere.png", dir / "dangling.png");
  REQUIRE(::mkfifo((dir / "fifo.png").c_str(), 0644) == 0);
  struct Case {
    std::string diff, needle;
  };
  const std::string same = "the difference image would replace it; give another --diff path";
  const Case cases[] = {
      {a, "is the same file as the first image, " + a + ": " + same},
      {b, "is the same file as the second image, " + b + ": " + same},
      {(dir / "sub" / ".." / "A.png").string(), "the first image"},  // through ".."
      {(dir / "link_to_a.png").string(), "the first image"},         // a symbolic link to A
      {(dir / "a_folder").string(), "is a folder, not a file; give a file path such as"},
      {(dir / "missing" / "d.png").string(), "does not exist; create it, or give another path"},
      {"", "--diff: empty path"},
      // The rename over the path replaced the node itself (`--diff /dev/null` as root).
      {(dir / "link_to_other.png").string(), "is a symbolic link: the difference image would replace the link"},
      {(dir / "dangling.png").string(), "is a symbolic link"},
      {(dir / "fifo.png").string(), "is not a regular file (a device, pipe or socket)"},
  };
  for (const Case& c : cases) {
    INFO("--diff '" << c.diff << "'");
    std::string out, err;
    CHECK(runTerracut("compare '" + a + "' '" + b + "' --diff '" + c.diff + "'", &out, &err) == 2);
    CHECK_MESSAGE(err.find(c.needle) != std::string::npos, "stderr: " << err);
    CHECK(out.empty());  // refused before the comparison
    CHECK(slurp(a) == bytes_a);
    CHECK(slurp(b) == bytes_b);
  }
  // A's link as input A, A itself as --diff: the same file too.
  std::string out, err;
  CHECK(runTerracut("compare '" + (dir / "link_to_a.png").string() + "' '" + b + "' --diff '" + a + "'", &out, &err) == 2);
  CHECK_MESSAGE(err.find("the first image") != std::string::npos, "stderr: " << err);
  CHECK(slurp(a) == bytes_a);
  CHECK(fs::is_symlink(dir / "link_to_other.png"));
  CHECK(fs::is_symlink(dir / "dangling.png"));
  CHECK(fs::is_fifo(dir / "fifo.png"));
  // Another path is written (1 of 24 pixels differs: a mismatch).
  CHECK(runTerracut("compare '" + a + "' '" + b + "' --diff '" + (dir / "d.png").string() + "'", &out, &err) == 1);
  CHECK(readPng((dir / "d.png").string()).pixel(1, 1)[2] == 255);
  CHECK(slurp(a) == bytes_a);
  fs::remove_all(dir);
}

TEST_CASE("compare: a --diff image the file system does not take is a runtime failure (exit 1) with the OS's reason") {
  // stbi_write_png ignores fwrite's and fclose's results: on a full disk it left a truncated
  // diff image and compare exited 0. The file size limit (bash's ulimit -f 1: 1 KiB, SIGXFSZ
  // ignored) stands in for the full disk; the diff of two noise images is some 12 kB.
  const fs::path dir = scratchDir("diff_write_failure");
  const std::string a = (dir / "a.png").string(), b = (dir / "b.png").string();
  const std::string d = (dir / "d.png").string();
  Image ia(64, 64), ib(64, 64);
  unsigned x = 12345;
  for (auto& v : ia.rgb) v = uint8_t((x = x * 1103515245u + 12345u) >> 24);
  for (auto& v : ib.rgb) v = uint8_t((x = x * 1103515245u + 12345u) >> 24);
  writePng(a, ia);
  writePng(b, ib);
  const std::string err_file = (dir / "err.txt").string();
  const std::string cmd = "bash -c \"ulimit -f 1; trap '' XFSZ; exec '" + std::string(TERRACUT_BINARY) + "' compare '" + a +
                          "' '" + b + "' --diff '" + d + "' >/dev/null 2>'" + err_file + "'\"";
  const int status = std::system(cmd.c_str());
  const std::string err = slurp(err_file);
  CHECK_MESSAGE((WIFEXITED(status) ? WEXITSTATUS(status) : -1) == 1, err);
  CHECK_MESSAGE(err.find("--diff: cannot write " + d) != std::string::npos, err);
  CHECK_MESSAGE(err.find("File too large") != std::string::npos, err);
  CHECK_FALSE(fs::exists(d));
  int temporaries = 0;
  for (const auto& e : fs::directory_iterator(dir)) temporaries += e.path().filename().string().rfind("d.png.tmp", 0) == 0;
  CHECK(temporaries == 0);
  // Two folders: the comparison still ends with its JSON line, then exit 1 naming the image.
  const fs::path fa = dir / "fa", fb = dir / "fb", fd = dir / "fd";
  fs::create_directories(fa);
  fs::create_directories(fb);
  writePng((fa / "frame_00000.png").string(), ia);
  writePng((fb / "frame_00000.png").string(), ib);
  const std::string out_file = (dir / "out.txt").string();
  const std::string fcmd = "bash -c \"ulimit -f 1; trap '' XFSZ; exec '" + std::string(TERRACUT_BINARY) + "' compare '" +
                           fa.string() + "' '" + fb.string() + "' --diff '" + fd.string() + "' >'" + out_file + "' 2>'" +
                           err_file + "'\"";
  const int fstatus = std::system(fcmd.c_str());
  const std::string ferr = slurp(err_file);
  CHECK_MESSAGE((WIFEXITED(fstatus) ? WEXITSTATUS(fstatus) : -1) == 1, ferr);
  CHECK_MESSAGE(ferr.find("--diff: cannot write " + (fd / "frame_00000.png").string()) != std::string::npos, ferr);
  const auto fj = nlohmann::json::parse(slurp(out_file));
  CHECK(fj["compared"] == 1);
  CHECK(fj["match"] == false);
  CHECK_FALSE(fs::exists(fd / "frame_00000.png"));
  // Its JSON line on a full standard output: exit 1 with the reason (it exited 0, output lost).
  const int full = std::system(("'" + std::string(TERRACUT_BINARY) + "' compare '" + a + "' '" + a + "' >/dev/full 2>'" +
                                err_file + "'").c_str());
  CHECK((WIFEXITED(full) ? WEXITSTATUS(full) : -1) == 1);
  CHECK_MESSAGE(slurp(err_file).find("cannot write the standard output: No space left on device") != std::string::npos,
                slurp(err_file));
  // Without the limit the same command writes it (exit 1: the images differ).
  CHECK(runTerracut("compare '" + a + "' '" + b + "' --diff '" + d + "'", nullptr) == 1);
  CHECK(readPng(d).width == 64);
  fs::remove_all(dir);
}
