// `terracut fee`: the 2D FEE model of one wedge (cutting/fee.h) from the command line, one
// JSON object on stdout (SPEC section 9). Angles in degrees at this boundary.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <string>

#include <nlohmann/json.hpp>

#include "app/commands.h"
#include "core/error.h"
#include "cutting/fee.h"

namespace terracut::app {

namespace {

constexpr double kDeg = 3.14159265358979323846 / 180.0;

void printHelp() {
  std::printf(
      "usage: terracut fee --rho_deg R --depth D [options]\n"
      "\n"
      "Evaluates the Fundamental Equation of Earthmoving with trial wedges (paper Eq. 1-3)\n"
      "for one 2D wedge and prints one JSON object (per unit tool width).\n"
      "\n"
      "required:\n"
      "  --rho_deg R        tool/soil angle rho, inside the soil, in (0, 180) [deg]\n"
      "  --depth D          tool penetration d, perpendicular to the slope line [m]\n"
      "options (default):\n"
      "  --alpha_deg A      slope inclination, positive rising away from the tool (0) [deg]\n"
      "  --phi_deg P        internal friction angle (35) [deg]\n"
      "  --delta_deg P      tool/soil friction angle (20) [deg]\n"
      "  --gamma G          specific weight (17658) [N/m^3]\n"
      "  --c C              cohesion (0) [Pa]\n"
      "  --ca C             tool/soil adhesion (0) [Pa]\n"
      "  --Q Q              surcharge per unit width, independent of beta (0) [N/m]\n"
      "  --q_pressure P     uniform surcharge pressure on the wedge's surface (0) [Pa]:\n"
      "                     Q(beta) = P d (cot rho + cot beta) inside the minimisation\n"
      "  --v_bw V           v_bw . i_b, blade speed relative to the wedge along the blade,\n"
      "                     positive up the blade (0) [m/s]. Eq. 3: delta' = tanh(-c1 V) delta,\n"
      "                     c_a' = tanh(-c1 V) c_a, so the default V = 0 gives delta' = 0 and\n"
      "                     c_a' = 0; use a negative V (e.g. -1) for the classic static case\n"
      "                     (wedge sliding up the blade, delta' ~ delta).\n"
      "  --v_h H --v_u U    instead of --v_bw: the slice velocity (h, u) [m/s]; v_bw is then\n"
      "                     found by the beta/delta' fixed point (solveFeeWithVelocity)\n"
      "  --c1 C             velocity smoothing c_1 of Eq. 3 (100) [s/m]\n"
      "  --k_sing K         singular resistance at the nominal depth (1e6) [N/m]\n"
      "  --nominal_depth D  depth of that resistance (1) [m]\n"
      "  --help             this text\n"
      "\n"
      "output keys: beta_deg, N_gamma, N_c, N_Q, N_a, Q (at the optimum), wedge_length,\n"
      "lever_fraction, force_per_width, normal_per_width,\n"
      "tangential_per_width, tool_force_per_width [h, u], delta_eff_deg, ca_eff, v_bw,\n"
      "singular, clamped_negative, active, velocity_iterations, velocity_converged, inputs.\n"
      "Exit code 2 on a missing or non-numeric value or an unknown flag.\n");
}

double parseNumber(const std::string& flag, const char* text) {
  char* end = nullptr;
  const double v = std::strtod(text, &end);
  if (end == text || *end != '\0' || !std::isfinite(v))
    throw Error("--" + flag + ": '" + text + "' is not a finite number");
  return v;
}

}  // namespace

int cmdFee(int argc, char** argv) {
  // Every flag with its default; NAN marks a value that must be given.
  std::map<std::string, double> values = {
      {"rho_deg", NAN}, {"depth", NAN},     {"alpha_deg", 0.0},   {"phi_deg", 35.0},
      {"delta_deg", 20.0}, {"gamma", 17658.0}, {"c", 0.0},       {"ca", 0.0},
      {"Q", 0.0},       {"v_bw", 0.0},     {"v_h", 0.0},         {"v_u", 0.0},
      {"c1", 100.0},    {"k_sing", 1.0e6}, {"nominal_depth", 1.0}, {"q_pressure", 0.0}};
  std::map<std::string, bool> given;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--help" || arg == "-h") {
      printHelp();
      return 0;
    }
    if (arg.rfind("--", 0) != 0) throw Error("unexpected argument '" + arg + "' (see terracut fee --help)");
    const std::string name = arg.substr(2);
    if (!values.count(name)) throw Error("unknown flag '" + arg + "' (see terracut fee --help)");
    if (given[name]) throw Error("flag '" + arg + "' given twice");
    if (i + 1 >= argc) throw Error("--" + name + ": missing value");
    values[name] = parseNumber(name, argv[++i]);
    given[name] = true;
  }
  for (const char* req : {"rho_deg", "depth"})
    if (!given[req]) throw Error(std::string("--") + req + " is required (see terracut fee --help)");
  const bool slice_velocity = given["v_h"] || given["v_u"];
  if (slice_velocity && given["v_bw"]) throw Error("--v_bw cannot be combined with --v_h/--v_u");

  SoilParams soil;
  soil.gamma = values["gamma"];
  soil.phi = values["phi_deg"] * kDeg;
  soil.c = values["c"];
  soil.delta = values["delta_deg"] * kDeg;
  soil.ca = values["ca"];
  soil.c1 = values["c1"];
  soil.k_sing = values["k_sing"];
  soil.nominal_depth = values["nominal_depth"];
  WedgeInput in;
  in.alpha = values["alpha_deg"] * kDeg;
  in.rho = values["rho_deg"] * kDeg;
  in.depth = values["depth"];
  in.Q = values["Q"];
  in.q_pressure = values["q_pressure"];

  const FeeResult r = slice_velocity
                          ? solveFeeWithVelocity(soil, in, Vec2(values["v_h"], values["v_u"]), 0.0)
                          : solveFee(soil, in, values["v_bw"]);
  const Vec2 f = toolForcePerWidth(r, in);

  nlohmann::ordered_json out;
  out["beta_deg"] = r.beta / kDeg;
  out["N_gamma"] = r.N_gamma;
  out["N_c"] = r.N_c;
  out["N_Q"] = r.N_Q;
  out["N_a"] = r.N_a;
  out["Q"] = r.Q;
  out["wedge_length"] = r.wedge_length;
  out["lever_fraction"] = r.lever_fraction;
  out["force_per_width"] = r.force_per_width;
  out["normal_per_width"] = r.normal_per_width;
  out["tangential_per_width"] = r.tangential_per_width;
  out["tool_force_per_width"] = {f.x(), f.y()};
  out["delta_eff_deg"] = r.delta_eff / kDeg;
  out["ca_eff"] = r.ca_eff;
  out["v_bw"] = r.v_bw;
  out["singular"] = r.singular;
  out["clamped_negative"] = r.clamped_negative;
  out["active"] = r.active;
  out["submerged_length"] = submergedToolLength(in);
  out["velocity_iterations"] = r.velocity_iterations;
  out["velocity_converged"] = r.velocity_converged;
  nlohmann::ordered_json echo;
  for (const char* k : {"rho_deg", "alpha_deg", "phi_deg", "delta_deg", "depth", "gamma", "c", "ca",
                        "Q", "q_pressure", "c1", "k_sing", "nominal_depth"})
    echo[k] = values[k];
  if (slice_velocity) {
    echo["v_h"] = values["v_h"];
    echo["v_u"] = values["v_u"];
  } else {
    echo["v_bw"] = values["v_bw"];
  }
  out["inputs"] = echo;
  std::printf("%s\n", out.dump(2).c_str());
  return 0;
}

}  // namespace terracut::app
