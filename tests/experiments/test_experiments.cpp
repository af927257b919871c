// The paper's two experiments (docs/model.md section 11; experiments/*.json), run end to end through
// the built `terracut run` on shortened, coarser versions of the committed scenes
// (--set grid.dx=0.1, --no-render), checking the qualitative results the paper reports:
// (a) excavator: the tangential FEE force has the sign of delta' and both change sign;
// (b) dome: rho = 60 deg on flat ground; rho = 60 deg + the dome's slope at each slice's wedge
//     (closed form; a known failure of the fixed slope window, see that test case);
// (c) dome: the surcharge from particles raises the FEE normal force;
// (d) dome: a large moment about the blade normal while only one side touches the dome.
// And the bucket example (experiments/bucket_scoop.json, not one of the paper's): the soil it
// holds at rest is carried, the volume budget closed every step.
//
// doctest_discover_tests runs every TEST_CASE in its own process: the dome checks are SUBCASEs
// of one TEST_CASE sharing two runs (function statics), and each run stops at the end of the
// last window it is checked on.
#include <doctest/doctest.h>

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

#include "test_process.h"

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
  const terracut::test::CapturedCommand c = terracut::test::captureCommand(cmd);
  INFO("command: " << cmd << "\noutput: " << c.out);
  REQUIRE(c.code == 0);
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

/// The dome's surface height [m] at (x, y): the plane z = 0 and the spherical cap of base
/// radius 2 m and height 0.8 m centred at (4, 1.5) (experiments/bulldozer_dome.json).
double domeHeight(double x, double y) {
  constexpr double r = 2.0, H = 0.8, cx = 4.0, cy = 1.5;
  constexpr double R = (r * r + H * H) / (2 * H), zc = H - R;
  const double q = R * R - (x - cx) * (x - cx) - (y - cy) * (y - cy);
  return q > 0.0 ? std::max(0.0, zc + std::sqrt(q)) : 0.0;
}

/// Slope [deg] of the dome's surface along +x at (x, y) (central difference of domeHeight).
double domeSlopeDeg(double x, double y) {
  constexpr double e = 1e-4;
  return std::atan((domeHeight(x + e, y) - domeHeight(x - e, y)) / (2 * e)) * 180.0 / M_PI;
}

/// The dome's surface is the plane z = 0 all along [x0, x1] at y.
bool flatAhead(double x0, double x1, double y) {
  for (int i = 0; i <= 100; ++i)
    if (domeHeight(x0 + (x1 - x0) * i / 100.0, y) != 0.0) return false;
  return true;
}

}  // namespace


TEST_CASE("flat_cut at 0.6 to 3 cells of travel per step: every step keeps every slice and the whole force") {
  // At dx 0.05 with dt 0.03 s (0.6 dx per step) the force fell to 0 in every fifth step, and
  // to half in others: a vertex above the ground lost volume, the highest tool point lay a
  // cell above the lip, the seeds' floor at the lip, and the lip's cells (their centres below
  // it) were no seeds, so no slice had samples. The floor now allows for a cell's half extent
  // along the tool line (docs/slope_estimation.md section 2, "The face below the lip").
  struct Case {
    const char* args;
    const char* tag;
  };
  for (const Case& c : {Case{"--set dt=0.03 --set duration=0.45", "dt03"}, Case{"--set dt=0.04 --set duration=0.6", "dt04"},
                        Case{"--set dt=0.01 --set duration=0.2 --set tool.motion.velocity=[3,0,0]", "v3"}}) {
    CAPTURE(c.args);
    const json f = runScene("flat_cut", std::string("--set grid.dx=0.05 --set particles.enabled=false ") + c.args, c.tag);
    const json& steps = f["steps"];
    REQUIRE(steps.size() >= 10);
    const double first = steps[0]["fee"]["normal"].get<double>();
    const int slices = steps[0]["fee"]["slices_active"].get<int>();
    REQUIRE(first > 0.0);
    for (const auto& s : steps) {
      CAPTURE(s["step"].get<int>());
      CHECK(s["fee"]["slices_active"].get<int>() == slices);
      CHECK(std::abs(s["fee"]["normal"].get<double>() - first) <= 0.01 * first);
    }
  }
}

TEST_CASE("excavator_cut: the tangential FEE force changes sign with delta'") {
  // Shortened to 4.0 s (of 4.8): the windows end at 3.8 s.
  const json f = runScene("excavator_cut", "--set duration=4.0", "excavator");
  // Steps where the plate is well in the soil (d > 0.3 m, 6 cells at dx = 0.1) and no wedge is
  // singular: the sign of the tangential force must be the sign of delta' (docs/model.md section 5: force . i_b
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
  CHECK(positive > 200);  // of ~300 steps before 3.5 s
  CHECK(negative > 25);   // of 50 steps after 3.5 s
  // The change happens when the boom stops.
  const double before = windowMean(f, 3.2, 3.45, [](const json& s) { return s["fee"]["delta_eff_mean_deg"].get<double>(); });
  const double after = windowMean(f, 3.55, 3.8, [](const json& s) { return s["fee"]["delta_eff_mean_deg"].get<double>(); });
  CHECK(before > 15.0);
  CHECK(after < -5.0);
}

TEST_CASE("bulldozer_dome: rho against the dome's slope, surcharge, one-sided moment (shared runs)") {
  // Without particles, 7.5 s (the whole crossing; per-slice records for the rho check); with
  // particles, 3.0 s (the surcharge window ends at 3 s). Before 3 s the two scenes are the
  // same but for the particles.
  static const json without = runScene("bulldozer_dome", "--slices --set particles.enabled=false", "dome_nop");
  static const json with = runScene("bulldozer_dome", "--slices --set duration=3.0", "dome_p");

  SUBCASE("rho on flat ground is the blade's 60 deg wherever the slope window sees only flat ground") {
    // rho = 60 deg + alpha (see the next test case); where the ground the estimator can see
    // (from the tool line to cutting.slope_march = 3 m ahead, plus a decay length 0.5 m) is
    // the flat plane, alpha = 0 and rho = 60 deg to the flat-ground accuracy of the 3D model,
    // 1 deg (tests/cutting/test_cutting_model.cpp).
    int flat = 0;
    double worst = 0.0;
    for (const json& s : without["steps"])
      for (const json& sl : s["slices"]) {
        if (!sl["active"].get<bool>() || sl["singular"].get<bool>()) continue;
        const Eigen::Vector3d a = vec(sl["line"][0]);
        // The slice's march gathers samples within w_s / 2 + dx / 2 of its mid-plane
        // (docs/model.md section 2), so its whole strip must be flat, not only its centre line:
        // the slice next to the dome's rim (y = -0.55 m) sees the rim 0.05 m up at y = -0.45 m.
        const double half = 0.5 * (0.1 + 0.1);  // w_s / 2 + dx / 2 at slice_width 0.1, dx 0.1 [m]
        if (!flatAhead(a.x() - 0.2, a.x() + 3.5, a.y() - half) || !flatAhead(a.x() - 0.2, a.x() + 3.5, a.y()) ||
            !flatAhead(a.x() - 0.2, a.x() + 3.5, a.y() + half))
          continue;
        ++flat;
        worst = std::max(worst, std::abs(sl["rho_deg"].get<double>() - 60.0));
      }
    MESSAGE("rho on flat ground: " << flat << " slices, worst |rho - 60 deg| = " << worst << " deg");
    REQUIRE(flat > 1000);
    CHECK(worst < 1.0);
  }

  SUBCASE("the surcharge from particles raises the FEE normal force") {
    auto normal = [](const json& s) { return s["fee"]["normal"].get<double>(); };
    // By 2 s the blade has pushed about 2 m of a 0.25 m deep cut: particles have piled up.
    const double n_with = windowMean(with, 2.0, 3.0, normal);
    const double n_without = windowMean(without, 2.0, 3.0, normal);
    const double q = windowMean(with, 2.0, 3.0, [](const json& s) { return s["surcharge"]["Q_mean"].get<double>(); });
    INFO("mean normal force with surcharge " << n_with << " N, without " << n_without << " N, mean Q " << q << " N/m");
    CHECK(q > 0.0);
    CHECK(n_with > 1.3 * n_without);
  }

  SUBCASE("particles press on the wedges, they do not pull: Q >= 0, and no force lost to a pulling load") {
    // Particles squeezed between the blade and the dome's flank slide up it, and their
    // friction lifts the flank: before the lower bound (particles/surcharge.h,
    // boundBelowByZero) 145 slice-steps of this run had Q < 0, down to -11.8 kN/m, and 24 of
    // them, on rising ground and 0.43-0.58 m deep, had Eq. 1 negative (clamped: no force).
    int active = 0, negative = 0, lost = 0;
    double worst = 0.0;
    for (const json& s : with["steps"])
      for (const json& sl : s["slices"]) {
        if (!sl["active"].get<bool>()) continue;
        ++active;
        const double q = sl["Q"].get<double>();
        if (q < 0.0) ++negative;
        worst = std::min(worst, q);
        if (sl["clamped_negative"].get<bool>() && sl["alpha_deg"].get<double>() > 0.0) ++lost;
      }
    MESSAGE("dome with particles: " << active << " active slices, " << negative << " with Q < 0 (worst " << worst
                                    << " N/m), " << lost << " on rising ground clamped to no force");
    REQUIRE(active > 1000);
    CHECK(negative == 0);
    CHECK(lost == 0);
  }

  SUBCASE("a large moment about the blade normal while one side meets the dome") {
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
    const double one_side = windowMean(without, 2.5, 4.0, ratio);
    const double flat = windowMean(without, 6.5, 7.5, ratio);  // past the dome: symmetric flat cut
    INFO("|M . n| / (|F| w/4): on the dome " << one_side << ", on flat ground " << flat);
    CHECK(one_side > 0.15);
    CHECK(flat < 0.02);
  }
}

TEST_CASE("bulldozer_dome: rho = 60 deg + the dome's slope over each slice's wedge") {
  // The closed form on the dome, window-independent: rho is the angle inside the soil between
  // the tool line (60 deg to the horizontal) and the slope line L, so rho = 60 deg + alpha,
  // and a slope line fitted to the surface of the wedge (from the tool to its front,
  // d (cot rho + cot beta) ahead, plus a margin of 3 dx) has a slope between the smallest and
  // the largest slope of the analytic dome along that segment at the slice's y. Checked on
  // every active, regular slice, to the 1 deg of flat ground.
  // The fixed window (cutting.slope_window = "fixed", slope_march = 3 m) fits terrain beyond
  // the wedge's front: at dx = 0.1, 4604 of 27500 slices (5.5 s) fell outside the bracket, by
  // up to 24 deg (rho 81 deg on flat ground 0.6 m before the dome's foot). The window that
  // follows the wedge (the default, docs/slope_estimation.md) is what makes this pass.
  const json f = runScene("bulldozer_dome", "--slices --set particles.enabled=false --set duration=5.5", "dome_rho");
  int total = 0, outside = 0;
  double worst = 0.0;
  for (const json& s : f["steps"])
    for (const json& sl : s["slices"]) {
      if (!sl["active"].get<bool>() || sl["singular"].get<bool>()) continue;
      const Eigen::Vector3d a = vec(sl["line"][0]), b = vec(sl["line"][1]);
      const double y = 0.5 * (a.y() + b.y());
      double lo = 1e9, hi = -1e9;
      // Over the slice's strip (w_s / 2 + dx / 2 of its mid-plane, where its march gathers
      // samples) as well as its centre line.
      for (double dy : {-0.1, 0.0, 0.1})
        for (int i = 0; i <= 60; ++i) {
          const double sd = domeSlopeDeg(a.x() + (b.x() + 0.3 - a.x()) * i / 60.0, y + dy);
          lo = std::min(lo, sd);
          hi = std::max(hi, sd);
        }
      const double rho = sl["rho_deg"].get<double>();
      const double excess = std::max({60.0 + lo - 1.0 - rho, rho - (60.0 + hi + 1.0), 0.0});
      ++total;
      if (excess > 0.0) ++outside;
      worst = std::max(worst, excess);
    }
  MESSAGE("rho outside 60 deg + [min, max] dome slope over the wedge (+-1 deg): " << outside << " of " << total
          << " slices, worst by " << worst << " deg");
  REQUIRE(total > 1000);
  CHECK(outside == 0);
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

TEST_CASE("excavator_cut at dx = w_s = 0.1 m: every slice as deep as the edge below the untouched ground ahead") {
  // The plate drags towards +x, its face looking there, so the ground ahead of every slice is
  // the untouched plane z = 0 and the edge is horizontal (both joint axes are -y): each active
  // slice's depth is -z of the edge centre (tool.position) and its submerged length
  // d / sin rho (hand values; no slice is buried). Two grids:
  // - the scene's: at dx = w_s the vertex columns lie on the slice boundaries; before the
  //   boundary tie in sliceToolPoints, round-off split a column between two slices: 258
  //   slice-steps in 174 of the 480 steps more than 1 % shallow (slice 10 at step 334: 0.19 m
  //   for 1.37 m) and 271 with a contact length more than 1 % off d / sin rho (mostly slice 0,
  //   whose force then acted near or at its tip);
  // - moved 0.0123 m along the width: the edge slices' columns lie 1.23 cm inside the plate's
  //   sides, where carved vertices keep the side's distance and give no more P_t; with the tip
  //   walk stopped at two cells for a plate thicker than 0.3 dx, the edge slice was 0.19 m deep
  //   for 0.64 m in 12 steps (the step's normal force 1.8 % low), and its contact 0.1-0.24 m
  //   short in 16 steps (below).
  for (const char* grid : {"", "--set 'grid.min=[-2.0,-4.4877,-1.7]' --set 'grid.max=[7.0,4.5123,0.4]'"}) {
    CAPTURE(grid);
    const json f = runScene("excavator_cut", std::string("--slices ") + grid, "excavator_depth");
    int active = 0, shallow = 0, short_contact = 0;
    double worst = 0.0;
    for (const json& s : f["steps"]) {
      const double expected = -s["tool"]["position"][2].get<double>();
      for (const json& x : s["slices"]) {
        if (!x["active"].get<bool>()) continue;
        ++active;
        const double d = x["depth"].get<double>();
        const double err = std::abs(d - expected) / expected;
        worst = std::max(worst, err);
        if (err > 0.01) ++shallow;
        const double length = d / std::sin(x["rho_deg"].get<double>() * M_PI / 180.0);
        if (std::abs(x["submerged_length"].get<double>() - length) > 0.01 * length) ++short_contact;
      }
    }
    MESSAGE(active << " active slice-steps, worst relative depth error " << worst << ", contact length off: "
                   << short_contact);
    CHECK(active > 20000);
    CHECK(shallow == 0);
    // On the moved grid the edge slice's highest P_t also lay more than 2 dx below L in 16
    // steps (the same sparse side column), so its contact was taken as buried, 0.1-0.24 m
    // short, its force acting lower on the blade, until the burial test read the highest P_t
    // walked up the tool while soil is in front (soilAlongTool).
    CHECK(short_contact == 0);
  }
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

TEST_CASE("the bucket example scoops soil, carries it out of the ground and dumps it, the budget closed every step") {
  // experiments/bucket_scoop.json at its own dx (0.05 m): the bucket drags, lifts and turns
  // its cavity up; the particles it holds at rest are carried (docs/model.md section 6). From
  // 4 s to 5 s it turns over forward: past a sphere's rest angle the carried soil is released.
  const json f = runScene("bucket_scoop", "--set grid.dx=0.05", "bucket");
  const double initial = f["meta"]["initial_soil_volume"].get<double>();
  // Whole particles of radius 0.1 m (particles.radius's default), no more than the cavity
  // (0.9 x 0.75 x 0.5 m) holds.
  const double vp = 4.0 / 3.0 * M_PI * 0.1 * 0.1 * 0.1;
  double worst = 0.0;
  const json* held = nullptr;  // the last step before the dump (the bucket still since 2.5 s)
  long released_at_rest = -1;  // released by 2.5 s, while the cavity turned up
  for (const json& s : f["steps"]) {
    const json& v = s["volume"];
    const double total = v["soil"].get<double>() + v["particles"].get<double>() + v["carried"].get<double>() +
                         v["lost"].get<double>() + v["discarded"].get<double>();
    worst = std::max(worst, std::abs(total - initial) / initial);
    const json& p = s["particles"];
    const long carried = p["carried"].get<long>();
    CHECK(p["spawned"].get<long>() == p["count"].get<long>() + p["merged"].get<long>() + p["lost"].get<long>() + carried);
    CHECK(std::abs(v["carried"].get<double>() - carried * vp) <= 1e-12 * carried * vp);
    CHECK(v["carried"].get<double>() <= 0.9 * 0.75 * 0.5);
    // While the bucket lifts and turns its cavity up (to 2.5 s) a particle carried early can
    // be released once the bucket has turned past the rest angle since (docs/model.md
    // section 6: released, then carried again at rest; the particle run is chaotic, and one
    // such release at 2.38 s appeared when the slope samples changed). From 2.5 s the bucket
    // is still: nothing more is released before the dump.
    const double t = s["t"].get<double>();
    if (t >= 2.5 - 1e-9 && released_at_rest < 0) released_at_rest = p["released"].get<long>();
    if (t >= 2.5 - 1e-9 && t <= 4.0 + 1e-9) CHECK(p["released"].get<long>() == released_at_rest);
    if (t <= 4.0 + 1e-9) held = &s;
  }
  CHECK(worst < 1e-12);
  REQUIRE(held != nullptr);
  const json& hp = (*held)["particles"];
  const long carried = hp["carried"].get<long>();
  MESSAGE("bucket_scoop at 4 s: spawned " << hp["spawned"] << ", carried " << carried << ", merged " << hp["merged"]
          << ", lost " << hp["lost"] << ", live " << hp["count"]);
  CHECK(carried >= 5);
  // Held still above the ground: the tool bears at least the carried soil's weight.
  CHECK(-hp["tool_force"][2].get<double>() >= 0.999 * carried * 1800.0 * vp * 9.81);
  // Turned over: all of it given back, nothing left on the tool.
  const json& last = f["steps"].back()["particles"];
  MESSAGE("bucket_scoop at the end: carried " << last["carried"] << ", released " << last["released"] << ", merged "
          << last["merged"] << ", lost " << last["lost"] << ", live " << last["count"]);
  CHECK(last["carried"].get<long>() == 0);
  CHECK(last["released"].get<long>() >= carried);
  CHECK(f["steps"].back()["volume"]["carried"].get<double>() == 0.0);
  CHECK(std::abs(last["tool_force"][2].get<double>()) < 1e-9);
}
