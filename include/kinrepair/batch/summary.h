// A batch's session summary (docs/batch.md, "The summary"): summary.json, summary.csv and index.html
// in the output folder, one row per take of the batch, made from each take's own report JSON and
// its record.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace kinrepair {

struct BatchSummaryRow {
  std::string name;    // the take's output name
  std::string input;   // the take as listed
  std::string status;  // "done", "failed" or "pending" (not run yet: another shard's, or stopped)
  std::string error;   // failed: why
  double seconds = 0;  // wall time of its repair (0 when not done)
  // From the take's report JSON (done takes only):
  long frames = 0;
  long markers = 0;
  long intervals = 0;
  long missing = 0, far_from_reference = 0, joint_disagreement = 0, relabelled = 0;  // intervals by reason
  long samples_filled = 0;
  double solve_rms_before_mm = 0;
  std::optional<double> solve_rms_after_mm;
  std::string report;  // the take's HTML report, relative to the output folder ("" when none)
};

// Fills the figures of `row` from a take's report JSON text (kinrepair repair --json). Throws
// FileError naming `where` when it is not such a report.
void read_report_figures(const std::string& json_text, const std::string& where, BatchSummaryRow& row);

// The fraction of a done take's samples (frames x markers) that the repair filled: how much of it a
// person should look at. "Worst first" sorts by it, failed takes before every done one.
double filled_fraction(const BatchSummaryRow& row);
// Rows in the order "worst first": failed, then by filled_fraction (larger first), then by the
// solve residual after the repair, then by name; pending takes last.
std::vector<const BatchSummaryRow*> worst_first(const std::vector<BatchSummaryRow>& rows);

std::string summary_json(const std::vector<BatchSummaryRow>& rows);
std::string summary_csv(const std::vector<BatchSummaryRow>& rows);
// Self-contained (no network): totals, a bar chart (inline SVG) of the worst takes first, and a table
// of every take, sortable by any column (a little inline script), linking each take's report.
std::string summary_html(const std::vector<BatchSummaryRow>& rows, const std::string& title);

}  // namespace kinrepair
