// Throughput of the FEE solver (cutting/fee.h): calls per second of solveFee and
// solveFeeWithVelocity over a spread of inputs (fixed seed), printed as JSON.
#include <cmath>
#include <cstdio>
#include <ctime>
#include <random>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/stopwatch.h"
#include "cutting/fee.h"

using namespace terracut;

namespace {

constexpr double kDeg = 3.14159265358979323846 / 180.0;

struct Sample {
  SoilParams soil;
  WedgeInput in;
  double v_bw;  ///< [m/s]
  Vec2 v_b;     ///< [m/s]
};

// Calls per second of process CPU time (std::clock): on a shared machine wall time also
// counts the time other processes hold the core. Wall-clock rates are reported beside it.
struct Rate {
  double cpu = 0.0, wall = 0.0;  ///< [calls/s]
};
template <class Fn>
Rate callsPerSecond(int n, Fn&& fn, double& sink) {
  const Stopwatch watch;
  const std::clock_t c0 = std::clock();
  for (int i = 0; i < n; ++i) sink += fn(i);
  const double cpu = double(std::clock() - c0) / CLOCKS_PER_SEC;
  const double wall = watch.seconds();
  return {n / cpu, n / wall};
}

}  // namespace

int main() {
  std::mt19937_64 rng(20240917);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  const int N = 20000;
  std::vector<Sample> samples(N);
  // The working range of a cutting simulation: rho 20-150 deg, alpha +-30 deg, phi 20-45 deg,
  // delta up to phi, d up to 2 m, moderate c, c_a, Q; velocities up to 2 m/s, with a quarter
  // of them near v_bw = 0 (direction changes, the expensive fixed points).
  for (Sample& s : samples) {
    s.soil.phi = (20 + 25 * U(rng)) * kDeg;
    s.soil.delta = U(rng) * s.soil.phi;
    s.soil.c = U(rng) < 0.5 ? 0.0 : 20000 * U(rng);
    s.soil.ca = U(rng) < 0.5 ? 0.0 : 5000 * U(rng);
    s.in.rho = (20 + 130 * U(rng)) * kDeg;
    s.in.alpha = (-30 + 60 * U(rng)) * kDeg;
    s.in.depth = 0.01 + 2 * U(rng);
    s.in.Q = U(rng) < 0.5 ? 0.0 : 5000 * U(rng);
    const double speed = U(rng) < 0.25 ? 0.02 * U(rng) : 2 * U(rng), th = 6.283185307179586 * U(rng);
    s.v_b = speed * Vec2(std::cos(th), std::sin(th));
    s.v_bw = U(rng) < 0.25 ? 0.02 * (U(rng) - 0.5) : 4 * (U(rng) - 0.5);
  }
  double sink = 0.0;
  const int reps = 5 * N;
  // Warm-up, then timed runs.
  callsPerSecond(N, [&](int i) { return solveFee(samples[i].soil, samples[i].in, samples[i].v_bw).force_per_width; }, sink);
  const Rate fee = callsPerSecond(reps, [&](int i) {
    const Sample& s = samples[i % N];
    return solveFee(s.soil, s.in, s.v_bw).force_per_width;
  }, sink);
  long solves = 0, unconverged = 0, fallback = 0;
  const Rate vel_cold = callsPerSecond(reps, [&](int i) {
    const Sample& s = samples[i % N];
    const FeeResult r = solveFeeWithVelocity(s.soil, s.in, s.v_b, 0.0);
    if (i < N) {
      solves += r.velocity_iterations;
      unconverged += !r.velocity_converged;
      fallback += r.velocity_iterations > 8;
    }
    return r.force_per_width;
  }, sink);
  // Warm start, as the 3D model does with each slice's previous beta.
  std::vector<double> guess(N);
  for (int i = 0; i < N; ++i) guess[i] = solveFeeWithVelocity(samples[i].soil, samples[i].in, samples[i].v_b, 0.0).beta;
  const Rate vel_warm = callsPerSecond(reps, [&](int i) {
    const Sample& s = samples[i % N];
    return solveFeeWithVelocity(s.soil, s.in, s.v_b, guess[i % N]).force_per_width;
  }, sink);

  nlohmann::ordered_json out;
  out["samples"] = N;
  out["calls"] = reps;
  auto put = [&](const char* name, const Rate& r) {
    out[name] = {{"calls_per_s_cpu", r.cpu}, {"us_per_call_cpu", 1e6 / r.cpu}, {"calls_per_s_wall", r.wall}};
  };
  put("solveFee", fee);
  put("solveFeeWithVelocity_cold", vel_cold);
  put("solveFeeWithVelocity_warm", vel_warm);
  out["velocity_mean_solves"] = double(solves) / N;
  out["velocity_fraction_root_finder"] = double(fallback) / N;
  out["velocity_unconverged"] = unconverged;
  out["checksum"] = sink;
  std::printf("%s\n", out.dump(2).c_str());
  return 0;
}
