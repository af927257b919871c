// `terracut fee` (docs/model.md section 9): runs the built binary and parses its JSON.
#include <doctest/doctest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <string>

#include <nlohmann/json.hpp>

#include "cutting/fee.h"
#include "test_process.h"

using namespace terracut;

namespace {

constexpr double kDeg = 3.14159265358979323846 / 180.0;

struct Run {
  int code = -1;
  std::string out;  ///< stdout and stderr together
};

Run run(const std::string& args) {
  const test::CapturedCommand c = test::captureCommand(std::string("\"") + TERRACUT_BINARY + "\" fee " + args + " 2>&1");
  return {c.code, c.out};
}

}  // namespace

TEST_CASE("a standard output that cannot be written is a runtime failure (exit 1) with the OS's reason") {
  // `terracut fee ... > /dev/full` exited 0 with the JSON lost (so did keys, compare and --help).
  if (!std::ifstream("/dev/full")) return;
  for (const std::string args : {"fee --rho_deg 60 --depth 0.5", "keys", "keys --markdown", "fee --help"}) {
    INFO("terracut " << args << " >/dev/full");
    const test::CapturedCommand c =
        test::captureCommand(std::string("\"") + TERRACUT_BINARY + "\" " + args + " 2>&1 >/dev/full");
    const std::string& err = c.out;
    CHECK(c.code == 1);
    CHECK_MESSAGE(err.find("error: cannot write the standard output: No space left on device\n") != std::string::npos, err);
    CHECK_MESSAGE(err.find("standard output") == err.rfind("standard output"), err);  // said once
  }
  CHECK(run("--rho_deg 60 --depth 0.5").code == 0);  // the same command with its output taken
}

TEST_CASE("terracut fee prints the library's solution as JSON") {
  const Run r = run("--rho_deg 55 --alpha_deg 10 --phi_deg 32 --delta_deg 18 --depth 0.4 --gamma 16000 "
                    "--c 3000 --ca 1500 --Q 250 --v_bw -0.004 --c1 80 --k_sing 5e5 --nominal_depth 0.5");
  REQUIRE(r.code == 0);
  const auto j = nlohmann::json::parse(r.out);
  SoilParams soil;
  soil.phi = 32 * kDeg;
  soil.delta = 18 * kDeg;
  soil.gamma = 16000;
  soil.c = 3000;
  soil.ca = 1500;
  soil.c1 = 80;
  soil.k_sing = 5e5;
  soil.nominal_depth = 0.5;
  WedgeInput in;
  in.alpha = 10 * kDeg;
  in.rho = 55 * kDeg;
  in.depth = 0.4;
  in.Q = 250;
  const FeeResult e = solveFee(soil, in, -0.004);
  // Printed with 17 significant digits, so agreement is to round-off of the degree conversion.
  CHECK(j.at("beta_deg").get<double>() == doctest::Approx(e.beta / kDeg).scale(0).epsilon(1e-14));
  CHECK(j.at("N_gamma").get<double>() == doctest::Approx(e.N_gamma).scale(0).epsilon(1e-14));
  CHECK(j.at("N_c").get<double>() == doctest::Approx(e.N_c).scale(0).epsilon(1e-14));
  CHECK(j.at("N_Q").get<double>() == doctest::Approx(e.N_Q).scale(0).epsilon(1e-14));
  CHECK(j.at("N_a").get<double>() == doctest::Approx(e.N_a).scale(0).epsilon(1e-14));
  CHECK(j.at("force_per_width").get<double>() == doctest::Approx(e.force_per_width).scale(0).epsilon(1e-14));
  CHECK(j.at("normal_per_width").get<double>() == doctest::Approx(e.normal_per_width).scale(0).epsilon(1e-14));
  CHECK(j.at("tangential_per_width").get<double>() == doctest::Approx(e.tangential_per_width).scale(0).epsilon(1e-14));
  CHECK(j.at("delta_eff_deg").get<double>() == doctest::Approx(std::tanh(0.32) * 18).scale(0).epsilon(1e-13));
  CHECK(j.at("ca_eff").get<double>() == doctest::Approx(std::tanh(0.32) * 1500).scale(0).epsilon(1e-13));
  CHECK(j.at("singular").get<bool>() == false);
  CHECK(j.at("clamped_negative").get<bool>() == false);
  CHECK(j.at("inputs").at("rho_deg").get<double>() == 55.0);
  CHECK(j.at("inputs").at("Q").get<double>() == 250.0);
  CHECK(j.at("inputs").at("nominal_depth").get<double>() == 0.5);
}

TEST_CASE("terracut fee defaults, Rankine and the singular flag") {
  // delta 0 makes v_bw irrelevant: Rankine passive, phi = 30: Kp = 3, N_gamma = 1.5.
  Run r = run("--rho_deg 90 --depth 1 --phi_deg 30 --delta_deg 0");
  REQUIRE(r.code == 0);
  auto j = nlohmann::json::parse(r.out);
  CHECK(j.at("beta_deg").get<double>() == doctest::Approx(30.0).scale(0).epsilon(1e-12));
  CHECK(j.at("N_gamma").get<double>() == doctest::Approx(1.5).scale(0).epsilon(1e-12));
  CHECK(j.at("force_per_width").get<double>() == doctest::Approx(17658 * 1.5).scale(0).epsilon(1e-12));
  CHECK(j.at("delta_eff_deg").get<double>() == 0.0);
  CHECK_MESSAGE(r.out.find("-0.0") == std::string::npos, r.out);  // 0 printed as 0
  CHECK(j.at("inputs").at("velocity").get<std::string>() == "static");
  // Without a velocity: the static case, delta' = delta and c_a' = c_a (the classic FEE; the
  // default used to be v_bw = 0, which gives delta' = c_a' = 0 and ignored --delta_deg and
  // --ca). The same as a saturated Eq. 3 (v_bw -1: tanh(100) = 1 in doubles); v_bw = 0 gives 0.
  const std::string wedge = "--rho_deg 60 --depth 0.5 --delta_deg 20 --ca 1000";
  Run s = run(wedge);
  REQUIRE(s.code == 0);
  const auto js = nlohmann::json::parse(s.out);
  CHECK(js.at("delta_eff_deg").get<double>() == doctest::Approx(20.0).scale(0).epsilon(1e-15));
  CHECK(js.at("ca_eff").get<double>() == 1000.0);
  Run saturated = run(wedge + " --v_bw -1");
  REQUIRE(saturated.code == 0);
  CHECK(js.at("force_per_width").get<double>() ==
        nlohmann::json::parse(saturated.out).at("force_per_width").get<double>());
  Run zero = run(wedge + " --v_bw 0");
  REQUIRE(zero.code == 0);
  CHECK(nlohmann::json::parse(zero.out).at("delta_eff_deg").get<double>() == 0.0);
  CHECK(j.at("inputs").at("gamma").get<double>() == 17658.0);
  r = run("--rho_deg 140 --depth 0.3 --v_bw -1");
  REQUIRE(r.code == 0);
  j = nlohmann::json::parse(r.out);
  CHECK(j.at("singular").get<bool>() == true);
  CHECK(j.at("force_per_width").get<double>() == doctest::Approx(3e5).scale(0).epsilon(1e-15));
  // Slice velocity instead of v_bw: horizontal motion is the static case.
  r = run("--rho_deg 60 --depth 0.5 --v_h 1 --v_u 0");
  REQUIRE(r.code == 0);
  j = nlohmann::json::parse(r.out);
  CHECK(j.at("delta_eff_deg").get<double>() == doctest::Approx(20.0).scale(0).epsilon(1e-12));
  CHECK(j.at("velocity_converged").get<bool>() == true);
}

TEST_CASE("terracut fee --v_h/--v_u: approach_gated holds the force a kinematic slice logs (pulled back: adhesion only)") {
  // docs/model.md section 5, "Retreating and sliding slices": the passive part is scaled by
  // g = max(0, tanh(c1 a)), a the wedge speed; the adhesion c_a' d / sin rho is kept. The
  // top-level fields stay the wedge's, ungated.
  const std::string wedge = "--rho_deg 60 --depth 0.5 --ca 1000";
  Run pushed = run(wedge + " --v_h 1 --v_u 0");
  REQUIRE(pushed.code == 0);
  const auto p = nlohmann::json::parse(pushed.out);
  const auto& pg = p.at("approach_gated");
  CHECK(pg.at("v_w").get<double>() > 0.0);
  CHECK(pg.at("passive_gate").get<double>() == 1.0);  // tanh(100 a) for a ~ 0.87 m/s
  for (const char* k : {"force_per_width", "normal_per_width", "tangential_per_width"})
    CHECK(pg.at(k).get<double>() == p.at(k).get<double>());
  Run back = run(wedge + " --v_h -1 --v_u 0");
  REQUIRE(back.code == 0);
  const auto b = nlohmann::json::parse(back.out);
  const auto& bg = b.at("approach_gated");
  CHECK(bg.at("v_w").get<double>() < 0.0);
  CHECK(bg.at("passive_gate").get<double>() == 0.0);
  CHECK(bg.at("force_per_width").get<double>() == 0.0);
  CHECK(bg.at("normal_per_width").get<double>() == 0.0);
  {  // without adhesion the ungated wedge of a blade pulled back still pushes (3.3 kN/m)
    const auto nb = nlohmann::json::parse(run("--rho_deg 60 --depth 0.5 --v_h -1 --v_u 0").out);
    CHECK(nb.at("normal_per_width").get<double>() > 1000.0);
    CHECK(nb.at("approach_gated").at("normal_per_width").get<double>() == 0.0);
  }
  const double ca_eff = b.at("ca_eff").get<double>();
  CHECK(ca_eff == doctest::Approx(-1000.0).scale(0).epsilon(1e-12));  // v_bw > 0: tanh(-c1 v_bw) = -1
  CHECK(bg.at("tangential_per_width").get<double>() ==
        doctest::Approx(ca_eff * 0.5 / std::sin(60 * kDeg)).scale(0).epsilon(1e-12));
  // No velocity vector, no gate: the static wedge and --v_bw have no wedge speed.
  CHECK_FALSE(nlohmann::json::parse(run(wedge).out).contains("approach_gated"));
}

TEST_CASE("terracut fee rejects bad flags with exit code 2 and names them") {
  struct Bad {
    const char* args;
    const char* names;
  };
  for (const Bad& b : {Bad{"--rho_deg 60 --depth", "--depth"}, Bad{"--rho_deg sixty --depth 1", "--rho_deg"},
                       Bad{"--rho_deg 60 --depth 1 --gama 3", "--gama"}, Bad{"--depth 1", "--rho_deg"},
                       Bad{"--rho_deg 60 --depth 1 --c 1e999", "--c"}, Bad{"--rho_deg 60 --depth 1x", "--depth"},
                       Bad{"--rho_deg 60 --depth 1 --v_bw 1 --v_h 1", "--v_bw"},
                       // strtod read hexadecimal: --depth 0x10 was a 16 m wedge.
                       Bad{"--rho_deg 60 --depth 0x10", "--depth: '0x10' is not a finite number"},
                       Bad{"--rho_deg 0X1p6 --depth 1", "--rho_deg: '0X1p6' is not a finite number"},
                       // The singular cap k_sing d / d_nom overflows: the message named every
                       // flag but --nominal_depth, and printed 5e-324 as 0.000000.
                       Bad{"--rho_deg 179 --depth 1 --nominal_depth 5e-324", "--nominal_depth 5e-324"}}) {
    CAPTURE(b.args);
    const Run r = run(b.args);
    CHECK(r.code == 2);
    CHECK(r.out.find(b.names) != std::string::npos);
  }
  const Run h = run("--help");
  CHECK(h.code == 0);
  CHECK(h.out.find("--nominal_depth") != std::string::npos);
  CHECK(h.out.find("tanh") != std::string::npos);
}
