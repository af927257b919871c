// Speed against error (docs/batch.md, study section): the runs of a batch judged against a
// reference (one of its runs, a run folder, or the analytic flat cut), a Pareto front of
// error against ms per step, and fitted orders of convergence along numeric axes.
#pragma once

#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "scene/scene.h"

namespace terracut::batch {

/// The series of one run that the metrics compare, one value per step.
struct RunSeries {
  std::vector<double> t;          ///< step time [s]
  std::vector<double> normal;     ///< FEE normal force [N]
  std::vector<double> tangential; ///< FEE tangential force [N]
  std::vector<double> force;      ///< |FEE force| [N]
  std::vector<double> rho_deg;    ///< mean tool/soil angle over active slices [deg]
  std::vector<double> depth;      ///< mean slice depth [m]
  std::vector<double> surcharge;  ///< mean surcharge Q [N/m]
  std::vector<double> removed;    ///< removed volume so far [m^3]
};

/// Read the series out of a run's forces.json.
RunSeries readSeries(const std::filesystem::path& run_dir);

/// The analytic flat cut (docs/model.md section 10): for a plate in a straight cut on flat
/// ground, the FEE force is width x the 2D FEE force (paper Eq. 1-3 on the exact wedge:
/// alpha = 0, rho from the plate normal, depth from the tip) at every step, and the removed
/// volume is width x the area swept by the plate's section below the ground (the section
/// translated by v t, a Minkowski sum). Throws Error naming what makes the scene unfit
/// (not a plate, not flat ground, not a straight cut along the plate's normal plane,
/// particles on). A plan with this reference is refused before it runs when one of its runs'
/// scenes is unfit (batch::parsePlan).
RunSeries analyticFlatCut(const Scene& scene, const std::vector<double>& t);
std::filesystem::path defaultPlotScript();  ///< $TERRACUT_PLOT_STUDY or next to the executable; empty if none

/// Relative error of a run against the reference for one metric:
///   *_rms: RMS over the run's steps of (run - reference at the same t) / RMS of the reference;
///   normal_peak: |peak - peak_ref| / peak_ref; removed_volume: last step, |V - V_ref| / V_ref.
/// NaN when the reference is zero for that metric.
double metricError(const std::string& metric, const RunSeries& run, const RunSeries& ref);

/// Indices of the Pareto-optimal points when minimising both x and y (ties kept).
std::vector<size_t> paretoFront(const std::vector<double>& x, const std::vector<double>& y);

/// Least-squares slope of log(err) against log(h): the order p in err ~ C h^p. Needs >= 2
/// points with h > 0 and err > 0 (others are skipped); NaN otherwise.
double fittedOrder(const std::vector<double>& h, const std::vector<double>& err);

struct StudyOptions {
  bool figures = true;                   ///< run tools/plot_study.py (python3 + matplotlib)
  std::filesystem::path plot_script;     ///< default: defaultPlotScript() (next to the executable)
  /// The plan whose reference, metrics and pareto_time judge the runs (null: the one in
  /// DIR/batch.json); the runs themselves always come from DIR/batch.json.
  nlohmann::json plan;
};

/// Remove an earlier study's report and figures from `dir` (study.json, study.csv, study.md,
/// pareto.png, convergence.png, figures.log): a study that fails, or is stopped, must not
/// leave the last one's report beside its own batch.json. The script writes convergence.png
/// only when there is a convergence to draw and --no-figures writes none, so an old figure
/// also stayed beside a study.json it does not show.
void removeStudyOutputs(const std::filesystem::path& dir);

/// Build DIR/study.json, study.csv, study.md (and the figures) from a finished batch folder.
/// The figures of an earlier study in DIR are removed first; then the script writes
/// pareto.png, and convergence.png when study.json's convergence list is not empty (see
/// convergence in study.cpp). Returns study.json.
nlohmann::json buildStudy(const std::filesystem::path& dir, const StudyOptions& opt);

}  // namespace terracut::batch
