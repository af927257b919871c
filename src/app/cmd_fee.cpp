// `terracut fee`: the 2D FEE model of one wedge (cutting/fee.h) from the command line, one
// JSON object on stdout (docs/outputs.md). Angles in degrees at this boundary. Every flag is
// range-checked so that no input overflows a printed number: the output is all finite, or
// the command fails naming the inputs (exit 2).
#include <cmath>
#include <cstdio>
#include <map>
#include <memory>
#include <string>

#include <nlohmann/json.hpp>

#include "app/cli_support.h"
#include "app/commands.h"
#include "core/error.h"
#include "cutting/fee.h"
#include "scene/schema.h"

namespace terracut::app {

namespace {

constexpr double kDeg = 3.14159265358979323846 / 180.0;

struct FeeArgs {
  double rho_deg = NAN, depth = NAN, alpha_deg = 0.0, phi_deg = 35.0, delta_deg = 20.0, gamma = 17658.0;
  double c = 0.0, ca = 0.0, Q = 0.0, v_bw = 0.0, v_h = 0.0, v_u = 0.0, c1 = 100.0, k_sing = 1.0e6;
  double nominal_depth = 1.0;
  double q_pressure = 0.0;  ///< uniform surcharge pressure on the wedge's surface [Pa]
};

/// First non-finite number in `j` (its JSON path), or "" when all are finite.
std::string firstNonFinite(const nlohmann::ordered_json& j, const std::string& path = "") {
  if (j.is_number_float() && !std::isfinite(j.get<double>())) return path.empty() ? "(value)" : path;
  if (j.is_object()) {
    for (auto it = j.begin(); it != j.end(); ++it) {
      const std::string p = firstNonFinite(it.value(), path.empty() ? it.key() : path + "." + it.key());
      if (!p.empty()) return p;
    }
  } else if (j.is_array()) {
    for (size_t i = 0; i < j.size(); ++i) {
      const std::string p = firstNonFinite(j[i], path + "[" + std::to_string(i) + "]");
      if (!p.empty()) return p;
    }
  }
  return "";
}

/// How the velocity effect enters: the classic static wedge (no velocity given), a given v_bw,
/// or the slice velocity's fixed point.
enum class FeeVelocity { Static, Given, Slice };

int runFee(const FeeArgs& a, FeeVelocity velocity) {
  const bool slice_velocity = velocity == FeeVelocity::Slice;
  SoilParams soil;
  soil.gamma = a.gamma;
  soil.phi = a.phi_deg * kDeg;
  soil.c = a.c;
  soil.delta = a.delta_deg * kDeg;
  soil.ca = a.ca;
  soil.c1 = a.c1;
  soil.k_sing = a.k_sing;
  soil.nominal_depth = a.nominal_depth;
  WedgeInput in;
  in.alpha = a.alpha_deg * kDeg;
  in.rho = a.rho_deg * kDeg;
  in.depth = a.depth;
  in.Q = a.Q;
  in.q_pressure = a.q_pressure;

  // Without a velocity the paper's static assumption (the wedge slides up the blade:
  // delta' = delta, c_a' = c_a), the classic FEE of the given delta and c_a.
  const FeeResult r = slice_velocity                      ? solveFeeWithVelocity(soil, in, Vec2(a.v_h, a.v_u), 0.0)
                      : velocity == FeeVelocity::Static ? solveStaticFee(soil, in)
                                                          : solveFee(soil, in, a.v_bw);
  const Vec2 f = toolForcePerWidth(r, in);

  nlohmann::ordered_json out;
  // A zero printed as 0, not -0 (tanh(-c1 * 0) is -0: delta' and c_a' at v_bw = 0).
  auto z = [](double x) { return x == 0.0 ? 0.0 : x; };
  out["beta_deg"] = z(r.beta / kDeg);
  out["N_gamma"] = z(r.N_gamma);
  out["N_c"] = z(r.N_c);
  out["N_Q"] = z(r.N_Q);
  out["N_a"] = z(r.N_a);
  out["Q"] = z(r.Q);
  out["wedge_length"] = z(r.wedge_length);
  out["lever_fraction"] = z(r.lever_fraction);
  // The forces of a result, also after the approach gate below.
  auto forces = [&z](nlohmann::ordered_json& j, const FeeResult& x, const Vec2& tool_force) {
    j["force_per_width"] = z(x.force_per_width);
    j["normal_per_width"] = z(x.normal_per_width);
    j["tangential_per_width"] = z(x.tangential_per_width);
    j["tool_force_per_width"] = {z(tool_force.x()), z(tool_force.y())};
  };
  forces(out, r, f);
  out["delta_eff_deg"] = z(r.delta_eff / kDeg);
  out["ca_eff"] = z(r.ca_eff);
  out["v_bw"] = z(r.v_bw);
  out["singular"] = r.singular;
  out["clamped_negative"] = r.clamped_negative;
  out["active"] = r.active;
  out["submerged_length"] = submergedToolLength(in);
  out["velocity_iterations"] = r.velocity_iterations;
  out["velocity_converged"] = r.velocity_converged;
  if (slice_velocity) {
    // The approach gate of a kinematic tool's slice (docs/model.md section 5, "Retreating and
    // sliding slices"): the fields above are the wedge's, ungated; a 3D run of a kinematic
    // tool logs the gated ones. A blade pulled back (--v_h -1 at rho 60 deg) printed a normal
    // force of 3.3 kN/m where the run logs 0.
    const FeeResult g = gateOnApproach(r, soil.c1);
    nlohmann::ordered_json gated;
    gated["v_w"] = z(r.v_w);
    gated["passive_gate"] = z(g.passive_gate);
    forces(gated, g, toolForcePerWidth(g, in));
    out["approach_gated"] = gated;
  }
  nlohmann::ordered_json echo;
  const std::map<std::string, double> values = {
      {"rho_deg", a.rho_deg}, {"alpha_deg", a.alpha_deg}, {"phi_deg", a.phi_deg}, {"delta_deg", a.delta_deg},
      {"depth", a.depth},     {"gamma", a.gamma},         {"c", a.c},             {"ca", a.ca},
      {"Q", a.Q},             {"c1", a.c1},               {"k_sing", a.k_sing},   {"nominal_depth", a.nominal_depth},
      {"q_pressure", a.q_pressure}};
  for (const char* k : {"rho_deg", "alpha_deg", "phi_deg", "delta_deg", "depth", "gamma", "c", "ca", "Q", "q_pressure",
                        "c1", "k_sing", "nominal_depth"})
    echo[k] = values.at(k);
  if (slice_velocity) {
    echo["v_h"] = a.v_h;
    echo["v_u"] = a.v_u;
  } else if (velocity == FeeVelocity::Given) {
    echo["v_bw"] = a.v_bw;
  } else {
    echo["velocity"] = "static";
  }
  out["inputs"] = echo;
  const std::string bad = firstNonFinite(out);
  if (!bad.empty()) {
    // Every input that scales the force, in the shortest form that reads back (std::to_string
    // printed 5e-324 as 0.000000), --nominal_depth among them: the singular cap k_sing d /
    // d_nom overflows for a tiny one, and the message named every flag but that one.
    auto g = [](double x) { return schema::formatNumber(x); };
    throw Error(bad + " is not finite for --depth " + g(a.depth) + ", --gamma " + g(a.gamma) + ", --c " + g(a.c) +
                ", --ca " + g(a.ca) + ", --Q " + g(a.Q) + ", --q_pressure " + g(a.q_pressure) + ", --c1 " + g(a.c1) +
                ", --k_sing " + g(a.k_sing) + ", --nominal_depth " + g(a.nominal_depth) +
                ": an input is too large (or --nominal_depth too small)");
  }
  writeStdout(out.dump(2) + "\n");
  return 0;
}

}  // namespace

void addFeeCommand(CLI::App& root, int& exit_code) {
  auto args = std::make_shared<FeeArgs>();
  CLI::App* cmd = root.add_subcommand(
      "fee",
      "Evaluate the Fundamental Equation of Earthmoving with trial wedges (paper Eq. 1-3) for one 2D wedge and "
      "print one JSON object (per unit tool width).");
  FeeArgs& a = *args;
  // Ranges: the physical domain of each input, capped so that every product in Eq. 1-3 stays
  // finite (the scene keys' limit of 1e12, docs/scene_keys.md).
  const NumberRange angle_open{0.0, 180.0, true, true};
  const NumberRange friction{0.0, 89.0};
  const NumberRange nonneg{0.0, 1e12};
  const NumberRange positive{0.0, 1e12, true};
  const NumberRange speed{-1e4, 1e4};
  addNumber(*cmd, "--rho_deg", a.rho_deg, "tool/soil angle rho, inside the soil [deg]", angle_open)->required();
  addNumber(*cmd, "--depth", a.depth, "tool penetration d, perpendicular to the slope line [m]", NumberRange{0.0, 1e4})
      ->required();
  addNumber(*cmd, "--alpha_deg", a.alpha_deg, "slope inclination, positive rising away from the tool [deg]",
            NumberRange{-90.0, 90.0, true, true});
  addNumber(*cmd, "--phi_deg", a.phi_deg, "internal friction angle [deg]", friction);
  addNumber(*cmd, "--delta_deg", a.delta_deg, "tool/soil friction angle [deg]", friction);
  addNumber(*cmd, "--gamma", a.gamma, "specific weight [N/m^3]", nonneg);
  addNumber(*cmd, "--c", a.c, "cohesion [Pa]", nonneg);
  addNumber(*cmd, "--ca", a.ca, "tool/soil adhesion [Pa]", nonneg);
  addNumber(*cmd, "--Q", a.Q, "surcharge per unit width [N/m]", nonneg);
  addNumber(*cmd, "--q_pressure", a.q_pressure,
            "uniform surcharge pressure on the wedge surface [Pa]: Q(beta) = P d (cot rho + cot beta) "
            "inside the trial-wedge minimisation", nonneg);
  auto* v_bw = addNumber(*cmd, "--v_bw", a.v_bw,
                         "v_bw . i_b, blade speed relative to the wedge along the blade, positive up the blade "
                         "[m/s]. Eq. 3: delta' = tanh(-c1 V) delta bounded to [-phi, phi] (the blade's friction by the "
                         "soil's), c_a' = tanh(-c1 V) c_a (V = 0 gives delta' = 0 and c_a' = 0). Without --v_bw and "
                         "--v_h/--v_u: the static case, delta' = min(delta, phi) and c_a' = c_a (the wedge sliding up "
                         "the blade, the classic FEE).",
                         speed);
  auto* v_h = addNumber(*cmd, "--v_h", a.v_h,
                        "instead of --v_bw: the slice velocity h component [m/s]; v_bw is then found by the "
                        "beta/delta' fixed point (solveFeeWithVelocity)",
                        speed);
  auto* v_u = addNumber(*cmd, "--v_u", a.v_u, "instead of --v_bw: the slice velocity u component [m/s]", speed);
  v_bw->excludes(v_h);
  v_bw->excludes(v_u);
  addNumber(*cmd, "--c1", a.c1, "velocity smoothing c_1 of Eq. 3 [s/m]", NumberRange{0.0, 1e6});
  addNumber(*cmd, "--k_sing", a.k_sing, "singular resistance at the nominal depth [N/m]", nonneg);
  addNumber(*cmd, "--nominal_depth", a.nominal_depth, "depth of that resistance [m]", positive);
  cmd->footer(
      "Output keys: beta_deg, N_gamma, N_c, N_Q, N_a, Q, wedge_length, lever_fraction, force_per_width, normal_per_width, tangential_per_width, "
      "tool_force_per_width [h, u], delta_eff_deg, ca_eff, v_bw, singular, clamped_negative, active, "
      "submerged_length, velocity_iterations, velocity_converged, inputs. Exit code 2 on a missing, non-numeric, "
      "non-finite or out-of-range value, an unknown flag, or an output that would not be finite.");
  cmd->callback([args, v_bw, v_h, v_u, &exit_code] {
    const FeeVelocity velocity = v_h->count() > 0 || v_u->count() > 0 ? FeeVelocity::Slice
                                 : v_bw->count() > 0                 ? FeeVelocity::Given
                                                                     : FeeVelocity::Static;
    runCommand("fee", exit_code, [&] { return runFee(*args, velocity); });
  });
}

}  // namespace terracut::app
