// Output staging of `terracut run` (src/app/output_dir.*): nothing reaches DIR before
// commit(); commit() replaces files and a whole stale frames/ folder; an uncommitted
// staging folder is removed; writeFileAtomic leaves no temporary behind.
#include <doctest/doctest.h>
#include <sys/resource.h>
#include <unistd.h>

#include <csignal>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "app/output_dir.h"
#include "core/error.h"

namespace fs = std::filesystem;
using terracut::app::OutputDir;

namespace {

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

fs::path freshDir(const char* name) {
  const fs::path d = fs::temp_directory_path() / name;
  fs::remove_all(d);
  return d;
}

}  // namespace

TEST_CASE("staged files appear in DIR only on commit, a foreign folder needs overwrite and is replaced whole") {
  const fs::path dir = freshDir("terracut_test_output_dir");
  fs::create_directories(dir / "frames");
  { std::ofstream(dir / "frames" / "frame_00099.png") << "old"; }
  { std::ofstream(dir / "forces.json") << "old"; }
  { std::ofstream(dir / "keep.txt") << "mine"; }
  // Not written by terracut run (no marker): refused without overwrite, DIR untouched.
  CHECK_THROWS_AS(OutputDir(dir, false), terracut::Error);
  CHECK(slurp(dir / "keep.txt") == "mine");
  {
    OutputDir out(dir, true);
    CHECK(out.staging().parent_path() == fs::absolute(dir).parent_path());
    out.writeJson("forces.json", nlohmann::json{{"a", 1}}, -1);
    fs::create_directories(out.staging() / "frames");
    { std::ofstream(out.staging() / "frames" / "frame_00000.png") << "new"; }
    CHECK(slurp(dir / "forces.json") == "old");  // not yet
    out.commit();
    CHECK(!fs::exists(out.staging()));
  }
  CHECK(slurp(dir / "forces.json") == "{\"a\":1}\n");
  CHECK(!fs::exists(dir / "keep.txt"));                        // replaced whole
  CHECK(fs::exists(dir / "frames" / "frame_00000.png"));
  CHECK(!fs::exists(dir / "frames" / "frame_00099.png"));      // no stale frame
  CHECK(fs::exists(dir / OutputDir::kMarker));
  // A folder a run wrote is replaced without overwrite.
  {
    OutputDir again(dir, false);
    again.writeJson("forces.json", nlohmann::json{{"b", 2}}, -1);
    again.commit();
  }
  CHECK(slurp(dir / "forces.json") == "{\"b\":2}\n");
  fs::remove_all(dir);
}

TEST_CASE("an uncommitted run leaves DIR untouched and removes its staging folder") {
  const fs::path dir = freshDir("terracut_test_output_dir_fail");
  fs::path staging;
  {
    OutputDir out(dir, false);
    staging = out.staging();
    out.writeJson("summary.json", nlohmann::json::object());
    CHECK(fs::exists(staging / "summary.json"));
  }
  CHECK(!fs::exists(staging));
  CHECK(!fs::exists(dir / "summary.json"));
  fs::remove_all(dir);
}

TEST_CASE("writeFileAtomic writes the bytes and no temporary remains") {
  const fs::path dir = freshDir("terracut_test_atomic");
  fs::create_directories(dir);
  terracut::app::writeFileAtomic(dir / "x.txt", "hello\n");
  CHECK(slurp(dir / "x.txt") == "hello\n");
  int files = 0;
  for (const auto& e : fs::directory_iterator(dir)) files += e.is_regular_file();
  CHECK(files == 1);
  fs::remove_all(dir);
}

TEST_CASE("writeFileAtomic: a write the file system refuses is an OutputError with the OS's reason, nothing is left") {
  // It threw terracut::Error (exit 2, bad input) "write failed (disk full?)" without the reason,
  // and left the temporary behind. A full disk, as the kernel reports it to write(2): the file
  // size limit (RLIMIT_FSIZE, SIGXFSZ ignored) gives EFBIG "File too large" at 1 kB, in this
  // process only, restored after.
  const fs::path dir = freshDir("terracut_test_atomic_full");
  fs::create_directories(dir);
  rlimit old{};
  REQUIRE(::getrlimit(RLIMIT_FSIZE, &old) == 0);
  if (old.rlim_max != RLIM_INFINITY && old.rlim_max < 4096) return;  // cannot be lowered and raised back
  void (*old_handler)(int) = std::signal(SIGXFSZ, SIG_IGN);
  rlimit small = old;
  small.rlim_cur = 1024;
  REQUIRE(::setrlimit(RLIMIT_FSIZE, &small) == 0);
  std::string what;
  bool output_error = false;
  try {
    terracut::app::writeFileAtomic(dir / "big.json", std::string(4096, 'x'));
  } catch (const terracut::OutputError& e) {
    output_error = true;
    what = e.what();
  } catch (const std::exception& e) {
    what = e.what();
  }
  ::setrlimit(RLIMIT_FSIZE, &old);
  std::signal(SIGXFSZ, old_handler);
  CHECK_MESSAGE(output_error, what);
  CHECK_MESSAGE(what.find("cannot write " + (dir / "big.json").string()) != std::string::npos, what);
  CHECK_MESSAGE(what.find("File too large") != std::string::npos, what);
  CHECK(fs::is_empty(dir));  // neither the file nor its temporary
  // A folder that does not exist: the reason too.
  try {
    terracut::app::writeFileAtomic(dir / "no_such_dir" / "x.json", "{}");
    FAIL("wrote into a missing folder");
  } catch (const terracut::OutputError& e) {
    CHECK(std::string(e.what()).find("No such file or directory") != std::string::npos);
  }
  fs::remove_all(dir);
}

TEST_CASE("a symbolic link DIR stands for its target: the target is replaced and the link kept") {
  const fs::path base = freshDir("terracut_test_output_dir_link");
  const fs::path target = base / "scratch" / "run";
  const fs::path link = base / "project" / "run";
  fs::create_directories(target / "frames");
  fs::create_directories(link.parent_path());
  { std::ofstream(target / OutputDir::kMarker) << "marker"; }
  { std::ofstream(target / "frames" / "frame_00001.png") << "old"; }
  fs::create_directory_symlink(target, link);
  fs::path staging;
  {
    OutputDir out(link, false);
    staging = out.staging();
    CHECK(staging.parent_path() == fs::canonical(target.parent_path()));  // on the target's file system
    out.writeJson("forces.json", nlohmann::json{{"a", 1}}, -1);
    out.commit();
  }
  CHECK(fs::is_symlink(fs::symlink_status(link)));  // before: a real folder had taken its place
  CHECK(fs::read_symlink(link) == target);
  CHECK(slurp(target / "forces.json") == "{\"a\":1}\n");
  CHECK(!fs::exists(target / "frames"));  // replaced whole, as DIR itself is
  CHECK(!fs::exists(staging));
  for (const auto& entry : fs::directory_iterator(link.parent_path())) CHECK(entry.path() == link);

  // A link to nothing: refused, the link left as it was, nothing created.
  const fs::path dangling = base / "project" / "dangling";
  fs::create_directory_symlink(base / "missing", dangling);
  CHECK_THROWS_WITH_AS(OutputDir(dangling, false), doctest::Contains("does not exist"), terracut::Error);
  CHECK(fs::is_symlink(fs::symlink_status(dangling)));
  CHECK(!fs::exists(base / "missing"));
  fs::remove_all(base);
}

TEST_CASE("a mount point as DIR is refused before the run: rename(2) cannot replace it") {
  // A container's volume (`docker run -v $PWD/out:/out ... run SCENE --out /out`), a disk or a
  // tmpfs: the run computed everything, wrote it to the parent's file system, and failed at
  // its end (exit 1): "cannot move the old /out aside: Device or resource busy".
  for (const char* dir : {"/proc", "/"})
    CHECK_THROWS_WITH_AS(OutputDir(dir, false), doctest::Contains("is a mount point"), terracut::Error);
  // An empty tmpfs, where root may mount one (a container without the right skips this part).
  const fs::path mnt = freshDir("terracut_test_output_dir_mount");
  fs::create_directories(mnt);
  if (::geteuid() == 0 && std::system(("mount -t tmpfs -o size=64k tmpfs '" + mnt.string() + "' 2>/dev/null").c_str()) == 0) {
    const std::string such_as = "give a folder inside it, such as " + (mnt / "run").string();
    CHECK_THROWS_WITH_AS(OutputDir(mnt, false), doctest::Contains(such_as.c_str()), terracut::Error);
    {
      OutputDir inside(mnt / "run", false);  // a folder inside it is an ordinary DIR
      inside.commit();
    }
    CHECK(fs::is_regular_file(mnt / "run" / OutputDir::kMarker));
    CHECK(std::system(("umount '" + mnt.string() + "'").c_str()) == 0);
  }
  fs::remove_all(mnt);
}

TEST_CASE("a folder name up to the file systems' 255 bytes is taken, and its killed runs' staging found, a longer one is refused") {
  // ".NAME.partial-PID" beside DIR was too long for a NAME within ~30 bytes of 255 (85 CJK
  // characters are 255 bytes): a valid --out failed with "File name too long" (exit 1).
  const fs::path base = freshDir("terracut_test_output_dir_long_name");
  fs::create_directories(base);
  for (const size_t n : {200, 250, 255}) {
    INFO("a folder name of " << n << " bytes");
    const fs::path dir = base / std::string(n, 'd');
    fs::path staging;
    {
      OutputDir out(dir, false);
      staging = out.staging();
      CHECK(staging.filename().string().size() <= 255);
      out.writeJson("forces.json", nlohmann::json{{"a", 1}}, -1);
      out.commit();
    }
    CHECK(slurp(dir / "forces.json") == "{\"a\":1}\n");
    // A run killed by SIGKILL (pid 2147483646: no such process) leaves its staging folder; the
    // next run into DIR finds it by its name.
    const std::string name = staging.filename().string();
    const fs::path stale = base / (name.substr(0, name.rfind('-') + 1) + "2147483646");
    fs::create_directories(stale);
    CHECK(terracut::app::removeStaleStaging(dir) == 1);
    CHECK_FALSE(fs::exists(stale));
  }
  CHECK_THROWS_WITH_AS(OutputDir(base / std::string(256, 'd'), false), doctest::Contains("more than the 255"),
                       terracut::Error);
  fs::remove_all(base);
}
