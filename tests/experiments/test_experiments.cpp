// The paper's two experiments (SPEC section 11; experiments/*.json), run end to end through
// the built `terracut run` on shortened, coarser versions of the committed scenes
// (--set grid.dx=0.1, --no-render), checking the qualitative results the paper reports:
// (a) excavator: the tangential FEE force has the sign of delta' and both change sign;
// (b) dome: the mean rho rises, then falls as the blade crosses the dome;
// (c) dome: the surcharge from particles raises the FEE normal force;
// (d) dome: a large moment about the blade normal while only one side touches the dome.
#include <doctest/doctest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <string>
#include <algorithm>
#include <vector>

#include <nlohmann/json.hpp>

namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;

/// Runs `terracut run experiments/<scene>.json` with the given extra arguments into a fresh
/// temporary folder and returns the parsed forces.json (the folder is removed afterwards).
json runScene(const std::string& scene, const std::string& args, const std::string& tag) {
  const fs::path out = fs::temp_directory_path() / ("terracut_test_experiments_" + tag + "_" + std::to_string(::getpid()));
  std::error_code ec;
  fs::remove_all(out, ec);
  const std::string cmd = std::string("\"") + TERRACUT_BINARY + "\" run \"" + TERRACUT_SOURCE_DIR +
                          "/experiments/" + scene + ".json\" --out \"" + out.string() +
                          "\" --quiet --no-render --set grid.dx=0.1 " + args + " 2>&1";
  std::string log;
  FILE* p = popen(cmd.c_str(), "r");
  REQUIRE(p != nullptr);
  char buf[4096];
  size_t n;
  while ((n = fread(buf, 1, sizeof buf, p)) > 0) log.append(buf, n);
  const int status = pclose(p);
  INFO("command: " << cmd << "\noutput: " << log);
  REQUIRE(WIFEXITED(status));
  REQUIRE(WEXITSTATUS(status) == 0);
  std::ifstream in(out / "forces.json");
  REQUIRE(in.good());
  json j = json::parse(in);
  fs::remove_all(out, ec);
  return j;
}

/// Mean of f(step) over the steps with t in [t0, t1] that have cutting slices; count > 0.
double windowMean(const json& forces, double t0, double t1, const std::function<double(const json&)>& f,
                  int* count = nullptr) {
  double sum = 0.0;
  int k = 0;
  for (const json& s : forces["steps"]) {
    const double t = s["t"].get<double>();
    if (t < t0 || t > t1 || s["fee"]["slices_active"].get<int>() == 0) continue;
    sum += f(s);
    ++k;
  }
  if (count) *count = k;
  REQUIRE(k > 0);
  return sum / k;
}

Eigen::Vector3d vec(const json& a) { return Eigen::Vector3d(a[0].get<double>(), a[1].get<double>(), a[2].get<double>()); }

/// The dome scene without particles, full length (shared by tests b and d).
const json& domeWithoutParticles() {
  static const json j = runScene("bulldozer_dome", "--set particles.enabled=false", "dome_nop");
  return j;
}

}  // namespace

TEST_CASE("excavator_cut: the tangential FEE force changes sign with delta'") {
  const json f = runScene("excavator_cut", "", "excavator");
  // Steps where the plate is well in the soil (d > 0.3 m, 6 cells at dx = 0.1) and no wedge is
  // singular: the sign of the tangential force must be the sign of delta' (SPEC 5: force . i_b
  // = w_s F sin delta' with c_a = 0), and both signs must occur.
  int positive = 0, negative = 0;
  for (const json& s : f["steps"]) {
    const json& fee = s["fee"];
    if (fee["slices_active"].get<int>() == 0 || fee["slices_singular"].get<int>() > 0) continue;
    if (fee["depth_mean"].get<double>() < 0.3) continue;
    const double delta = fee["delta_eff_mean_deg"].get<double>();
    const double tangential = fee["tangential"].get<double>();
    INFO("t = " << s["t"].get<double>() << " s: delta' = " << delta << " deg, tangential = " << tangential << " N");
    if (delta > 1.0) {
      CHECK(tangential > 0.0);
      ++positive;
    } else if (delta < -1.0) {
      CHECK(tangential < 0.0);
      ++negative;
    }
  }
  // Both joints turn until 3.5 s (delta' = +delta while dragging), the bucket alone after.
  CHECK(positive > 200);
  CHECK(negative > 50);
  // The change happens when the boom stops.
  const double before = windowMean(f, 3.2, 3.45, [](const json& s) { return s["fee"]["delta_eff_mean_deg"].get<double>(); });
  const double after = windowMean(f, 3.55, 3.8, [](const json& s) { return s["fee"]["delta_eff_mean_deg"].get<double>(); });
  CHECK(before > 15.0);
  CHECK(after < -5.0);
}

TEST_CASE("bulldozer_dome: rho rises, then falls as the blade crosses the dome") {
  const json& f = domeWithoutParticles();
  auto rho = [](const json& s) { return s["fee"]["rho_mean_deg"].get<double>(); };
  // The blade (60 deg to the ground) meets the dome's rising flank around t = 1.5-2.5 s and
  // its far flank around 4-5.5 s (dome from x = 2 to 6, blade at 1 m/s).
  const double early = windowMean(f, 0.0, 0.5, rho);
  const double mid = windowMean(f, 1.5, 2.5, rho);
  const double late = windowMean(f, 4.0, 5.5, rho);
  INFO("mean rho: early " << early << ", mid " << mid << ", late " << late << " deg");
  CHECK(std::abs(early - 60.0) < 3.0);
  CHECK(mid > early + 5.0);
  CHECK(late < mid - 10.0);
  CHECK(late < early - 3.0);
}

TEST_CASE("bulldozer_dome: the surcharge from particles raises the FEE normal force") {
  const std::string shortened = "--set duration=3.0";
  const json with = runScene("bulldozer_dome", shortened, "dome_p");
  const json without = runScene("bulldozer_dome", shortened + " --set particles.enabled=false", "dome_np");
  auto normal = [](const json& s) { return s["fee"]["normal"].get<double>(); };
  // By 2 s the blade has pushed about 2 m of a 0.25 m deep cut: particles have piled up.
  const double n_with = windowMean(with, 2.0, 3.0, normal);
  const double n_without = windowMean(without, 2.0, 3.0, normal);
  const double q = windowMean(with, 2.0, 3.0, [](const json& s) { return s["surcharge"]["Q_mean"].get<double>(); });
  INFO("mean normal force with surcharge " << n_with << " N, without " << n_without << " N, mean Q " << q << " N/m");
  CHECK(q > 0.0);
  CHECK(n_with > 1.3 * n_without);
}

TEST_CASE("bulldozer_dome: a large moment about the blade normal while one side meets the dome") {
  const json& f = domeWithoutParticles();
  constexpr double kWidth = 5.0, kLength = 2.5;  // the scene's blade [m]
  // |M . n| about the blade centre (local (0, length/2, 0)) relative to |F| width / 4, the
  // moment of the whole force acting at the middle of one half of the blade.
  auto ratio = [&](const json& s) {
    const json& q = s["tool"]["quat_wxyz"];
    const Eigen::Quaterniond rot(q[0].get<double>(), q[1].get<double>(), q[2].get<double>(), q[3].get<double>());
    const Eigen::Vector3d F = vec(s["fee"]["force"]), Mo = vec(s["fee"]["torque"]);
    const Eigen::Vector3d r = rot * Eigen::Vector3d(0, 0.5 * kLength, 0);
    const Eigen::Vector3d Mc = Mo - r.cross(F);
    const Eigen::Vector3d n = rot * Eigen::Vector3d::UnitZ();
    return std::abs(Mc.dot(n)) / (F.norm() * kWidth / 4.0);
  };
  const double one_side = windowMean(f, 2.5, 4.0, ratio);
  const double flat = windowMean(f, 6.5, 7.5, ratio);  // past the dome: symmetric flat cut
  INFO("|M . n| / (|F| w/4): on the dome " << one_side << ", on flat ground " << flat);
  CHECK(one_side > 0.15);
  CHECK(flat < 0.02);
}

TEST_CASE("bulldozer_dome: the surcharge never exceeds the weight of the particles alive by 5% (issue 12)") {
  // Filtered and bounded by the column weight (docs/wedge_physics.md): in every step the load
  // the wedges carry (sum of Q(beta) w) and the load lying on the footprints stay below the
  // weight of all live particles (+5%).
  const json with = runScene("bulldozer_dome", "--set duration=3.0", "dome_bound");
  int steps = 0;
  double worst = 0.0;
  for (const json& s : with["steps"]) {
    const double w = s["surcharge"]["particle_weight"].get<double>();
    const double carried = std::abs(s["surcharge"]["force"][2].get<double>());
    const double lying = std::abs(s["surcharge"]["footprint_force"][2].get<double>());
    if (w > 0.0) worst = std::max(worst, std::max(carried, lying) / w);
    CHECK(carried <= 1.05 * w + 1e-9);
    CHECK(lying <= 1.05 * w + 1e-9);
    ++steps;
  }
  MESSAGE("surcharge / particle weight: at most " << worst << " over " << steps << " steps");
  CHECK(steps == 300);
}

TEST_CASE("excavator_cut: delta' = -delta within 1 deg after the boom stops (velocity_beta static, issue 12)") {
  // The static decomposition (docs/wedge_physics.md): after 3.5 s the plate slides up along
  // itself at v_bw ~ 0.5 m/s >> 1 / c1, so Eq. 3 saturates: delta' = -delta = -20 deg. (The
  // fixed point put the failure plane along the velocity and left delta' at -9 to -11 deg.)
  const json f = runScene("excavator_cut", "", "excavator_static");
  int n = 0;
  const double after = windowMean(f, 3.6, 4.8, [](const json& s) { return s["fee"]["delta_eff_mean_deg"].get<double>(); }, &n);
  MESSAGE("mean delta' from 3.6 s: " << after << " deg over " << n << " steps");
  CHECK(std::abs(after + 20.0) < 1.0);
  for (const json& s : f["steps"]) {
    if (s["t"].get<double>() < 3.6 || s["fee"]["slices_active"].get<int>() == 0) continue;
    CHECK(std::abs(s["fee"]["delta_eff_mean_deg"].get<double>() + 20.0) < 1.0);
  }
  const json fp = runScene("excavator_cut", "--set cutting.velocity_beta=fixed_point", "excavator_fp");
  const double after_fp = windowMean(fp, 3.6, 4.8, [](const json& s) { return s["fee"]["delta_eff_mean_deg"].get<double>(); });
  MESSAGE("fixed_point: mean delta' from 3.6 s: " << after_fp << " deg");
  CHECK(after_fp > -15.0);
  CHECK(after_fp < -5.0);
}
