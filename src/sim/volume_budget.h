// The soil volume budget of a run (docs/model.md section 9, forces.json "volume"): every
// cubic metre of the initial soil is in exactly one place, and the relative error of
//   soil + particles + pending + carried + lost + discarded = initial
// is the one closure figure of summary.json. The terms:
//  - soil: what the level set measures (VolumeTracker);
//  - particles: the volume of the live particles;
//  - pending: removed soil waiting to become particles (the tool's initial footprint until
//    the first wedge exists); logged together with particles as "particles";
//  - carried: particles that came to rest in the tool's cavity (a bucket's), carried with
//    the tool (particles/particle_system.h); 0 for a tool without a cavity;
//  - lost: particles that left the grid;
//  - discarded: without particles, the removed soil leaves the model (= removed_total).
#pragma once

#include <algorithm>
#include <cmath>

namespace terracut {

class VolumeBudget {
 public:
  /// `initial` [m^3]: the measured soil before the tool's first carve; `with_particles`:
  /// removed soil becomes particles (otherwise it is discarded).
  VolumeBudget(double initial, bool with_particles) : initial_(initial), soil_(initial), with_particles_(with_particles) {}

  void addRemoved(double v) { removed_total_ += v; }              ///< carved this step [m^3]
  void setSoil(double v) { soil_ = v; }                            ///< [m^3]
  /// Particle terms [m^3] (only with particles): live particles, pending deposit, lost,
  /// carried in the tool's cavity.
  void setParticles(double live, double pending, double lost, double carried) {
    particles_ = live + pending;
    lost_ = lost;
    carried_ = carried;
  }
  /// Close the budget after a step: track the largest relative error.
  void endStep() { max_error_ = std::max(max_error_, relativeError()); }

  double initial() const { return initial_; }
  double soil() const { return soil_; }
  double particles() const { return particles_; }  ///< live particles + pending [m^3]
  double lost() const { return lost_; }
  double removedTotal() const { return removed_total_; }
  double discarded() const { return with_particles_ ? 0.0 : removed_total_; }
  double carried() const { return carried_; }  ///< in the tool's cavity [m^3]
  /// soil + particles + carried + lost + discarded [m^3]
  double total() const { return soil_ + particles_ + carried_ + lost_ + discarded(); }
  double relativeError() const { return initial_ > 0.0 ? std::abs(total() - initial_) / initial_ : 0.0; }
  double maxRelativeError() const { return max_error_; }

 private:
  double initial_ = 0.0;
  double soil_ = 0.0;
  double particles_ = 0.0;
  double lost_ = 0.0;
  double carried_ = 0.0;
  double removed_total_ = 0.0;
  double max_error_ = 0.0;
  bool with_particles_ = false;
};

}  // namespace terracut
