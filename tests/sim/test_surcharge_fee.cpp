// Particles feed the FEE (docs/model.md sections 5 and 6; paper Eq. 1 and 2a): the surcharge Q that
// the particles measure on each wedge raises the slice's FEE force by Q N_Q, the rest of
// the wedge being the same as without particles.
#include <doctest/doctest.h>

#include <cmath>

#include "cutting/fee.h"
#include "particles/particle_system.h"
#include "scene/scene.h"
#include "sim/simulation.h"
#include "sim_helpers.h"

using namespace terracut;
using namespace terracut::simtest;
using nlohmann::json;

namespace {

/// Run the tiny cut with and without particles of the given density [kg/m^3] in lockstep and
/// compare every loaded slice against the 2D model with its load profile and against the
/// exact bracket below. (Before issue 12 a point check of the first-order formula
/// w_s Q N_Q(beta_Q) cos delta' was made to 15% / 3%; with Q(beta) neither end of the bracket
/// is first-order accurate for a load concentrated near the tool, measured up to 18% / 8%
/// off, and the check was dropped: the bracket is the sharp check.)
void compareWithAndWithoutParticles(double density) {
  // The tiny 1 m plate cut, 0.4 s (shorter than particles.rest_time = 0.5 s, so no particle
  // merges and the level set, hence every wedge's alpha, rho and d, is the same in both runs;
  // checked below). Particles of radius 0.05 m (about one per slice per step) pile up in
  // front of the plate and load the wedges.
  json doc = tinyCutScene();
  doc["duration"] = 0.4;
  json with = doc;
  with["particles"] = {{"enabled", true}, {"radius", 0.05}, {"density", density}};
  const Scene scene_off = loadSceneJson(doc, TERRACUT_TEST_DATA);
  const Scene scene_on = loadSceneJson(with, TERRACUT_TEST_DATA);
  Simulation off(scene_off), on(scene_on);
  const SoilParams& soil = scene_on.soil;

  int loaded = 0;            // slices with Q > 0 compared
  double sum_on = 0.0, sum_off = 0.0;
  double worst_lo = 0.0;     // (delta - w Q N_Q(beta_Q) cos delta') / delta
  double q_over_f_max = 0.0; // largest Q / F(0)
  while (!on.done()) {
    // The load profiles this step's wedges carry (issue 12: Q(beta) = the load within the
    // trial wedge's length, docs/wedge_physics.md).
    const std::map<int, SurchargeProfile> profiles = on.surchargeProfiles();
    off.step();
    on.step();
    REQUIRE(on.particles()->volumes().merged_count == 0);
    const CuttingResult& a = on.cutting();
    const CuttingResult& b = off.cutting();
    sum_on += a.normal;
    sum_off += b.normal;
    REQUIRE(a.slices.size() == b.slices.size());
    for (size_t n = 0; n < a.slices.size(); ++n) {
      const SliceRecord& s = a.slices[n];
      const SliceRecord& z = b.slices[n];
      INFO("step " << on.stepIndex() << " slice " << s.index << " Q = " << s.Q << " N/m");
      REQUIRE(s.index == z.index);
      // Same wedge geometry with and without particles.
      CHECK(std::abs(s.alpha - z.alpha) <= 1e-12);  // [rad], 0 on flat ground: absolute
      CHECK(s.rho == doctest::Approx(z.rho).scale(0).epsilon(1e-12));
      CHECK(s.depth == doctest::Approx(z.depth).scale(0).epsilon(1e-12));
      CHECK(z.Q == 0.0);
      if (!s.active || s.singular || z.singular || !(s.Q > 0.0)) continue;
      ++loaded;
      REQUIRE(profiles.count(s.index) == 1);
      const SurchargeProfile& profile = profiles.at(s.index);
      WedgeInput in;
      in.alpha = s.alpha;
      in.rho = s.rho;
      in.depth = s.depth;
      in.profile = &profile;
      // The logged slice is the 2D model at its logged inputs (v_bw fixes delta' by Eq. 3)
      // with the slice's load profile; the logged Q is the load of the optimum, Q(beta).
      const FeeResult fq = solveFee(soil, in, s.v_bw);
      CHECK(fq.beta == doctest::Approx(s.beta).scale(0).epsilon(1e-6));
      CHECK(fq.Q == doctest::Approx(s.Q).scale(0).epsilon(1e-9));
      CHECK(s.width * fq.normal_per_width == doctest::Approx(s.normal).scale(0).epsilon(1e-6));
      // N_Q of Eq. 2a at the logged beta, rho, alpha and delta'.
      const double nq = std::sin(s.alpha + soil.phi + s.beta) / std::sin(s.delta_eff + s.rho + soil.phi + s.beta);
      CHECK(fq.N_Q == doctest::Approx(nq).scale(0).epsilon(1e-9));
      // No load at the same inputs reproduces the run without particles.
      in.profile = nullptr;
      const FeeResult f0 = solveFee(soil, in, s.v_bw);
      CHECK(s.width * f0.normal_per_width == doctest::Approx(z.normal).scale(0).epsilon(1e-6));
      CHECK(s.delta_eff == doctest::Approx(z.delta_eff).scale(0).epsilon(1e-9));
      q_over_f_max = std::max(q_over_f_max, s.Q / f0.force_per_width);

      // F = min over beta of [A(beta) + Q(beta) N_Q(beta)], Q(beta) the load within the
      // wedge's length (issue 12; before it, Q was one number for every beta). By minimality
      // of each wedge (beta_Q the optimum with the load, beta_0 without)
      //   Q(beta_Q) N_Q(beta_Q) <= F(Q) - F(0) <= Q(beta_0) N_Q(beta_0).
      // The bracket is exact (slack 1e-9 relative for round-off). With Q(beta) the
      // first-order accurate end is the upper one (envelope theorem: d/de min [A + e Q N_Q]
      // at e = 0 is Q(beta_0) N_Q(beta_0)); the lower end uses Q(beta_Q), which differs from
      // Q(beta_0) already at zeroth order when the load is not uniform along L. (Before
      // issue 12 Q did not depend on beta and the logged lower end was the point formula.)
      const double delta = s.normal - z.normal;
      const double c = s.width * std::cos(s.delta_eff);
      const double lo = c * s.Q * fq.N_Q, hi = c * profile.load(f0.wedge_length) * f0.N_Q;
      CHECK(delta > 0.0);
      CHECK(delta >= lo * (1 - 1e-9) - 1e-9);
      CHECK(delta <= hi * (1 + 1e-9) + 1e-9);
      worst_lo = std::max(worst_lo, (hi - delta) / delta);
    }
  }
  MESSAGE("particle density " << density << " kg/m^3: loaded slices compared: " << loaded << ", largest Q / F(0) " << q_over_f_max
          << ", worst (w Q(beta_0) N_Q(beta_0) cos d' - dN) / dN = " << worst_lo);
  CHECK(loaded >= 50);
  // Over the run the surcharge raises the total FEE normal force: by at least a tenth of
  // the largest Q / F(0) seen (a loose lower bound: not every slice is loaded all the time).
  CHECK(sum_on > sum_off * (1.0 + 0.1 * q_over_f_max));
}

}  // namespace

TEST_CASE("particles raise the FEE normal force by w_s Q N_Q cos(delta') per slice") {
  // Soil-weight particles (1800 kg/m^3) and light ones (1/20 of the weight): the logged
  // slice is the 2D model with its load profile, and the rise of the normal force lies in
  // the exact bracket [w Q(beta_Q) N_Q(beta_Q), w Q(beta_0) N_Q(beta_0)] cos delta'.
  compareWithAndWithoutParticles(1800.0);
  compareWithAndWithoutParticles(90.0);
}
