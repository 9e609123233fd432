// Helpers of the report tests: takes with gaps and repairs, and reading a report page back.
// Header-only: the test build compiles only *_test.cc files.
#pragma once

#include <string>

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "kinrepair/core/marker_take.h"
#include "report/encoding.h"
#include "kinrepair/synth/walker.h"

namespace kinrepair::testing {

// The walker take with `markers` markers (copies of its own, shifted sideways) and its gaps.
inline MarkerTake wide_walker_take(int frames, int markers, unsigned seed = 1) {
  synth::WalkerOptions options;
  options.frames = frames;
  options.seed = seed;
  const MarkerTake base = synth::make_walker_take(options);
  MarkerTake take(frames, markers);
  take.rate = base.rate;
  take.first_frame = base.first_frame;
  take.source_units = "mm";
  for (int m = 0; m < markers; ++m) {
    const int b = m % base.num_markers(), copy = m / base.num_markers();
    take.labels[m] = copy == 0 ? base.labels[b] : base.labels[b] + "_" + std::to_string(copy);
    const Eigen::Vector3d shift(0.8 * copy, 0.0, 0.0);
    for (int f = 0; f < frames; ++f)
      if (base.valid(f, b)) take.set(f, m, base.position(f, b) + shift);
  }
  return take;
}

// A stand-in for a repair: every inner gap filled by linear interpolation, plus a spike (frames
// [first, first + 4] of marker 1 moved up 5 cm in the original, put back in the repair).
inline MarkerTake fake_repair(MarkerTake& original, int spike_first) {
  MarkerTake repaired = original;
  for (int m = 0; m < original.num_markers(); ++m) {
    for (const Gap& g : find_gaps(original, m)) {
      if (g.first == 0 || g.last == original.num_frames() - 1) continue;  // nothing to interpolate from
      const Eigen::Vector3d a = original.position(g.first - 1, m), b = original.position(g.last + 1, m);
      for (int f = g.first; f <= g.last; ++f) {
        const double t = static_cast<double>(f - g.first + 1) / (g.length() + 1);
        repaired.set(f, m, (1 - t) * a + t * b);
      }
    }
  }
  for (int f = spike_first; f < spike_first + 5; ++f) {
    if (!original.valid(f, 1)) original.set(f, 1, repaired.position(f, 1));
    repaired.set(f, 1, original.position(f, 1));
    original.position(f, 1).z() += 0.05;
  }
  return repaired;
}

// The parts of a report page.
struct ReportPage {
  nlohmann::json meta;
  std::string data;    // the decoded binary part
  std::string script;  // the inlined page script
};

// Splits a page into its meta JSON, decoded data and script.
inline ReportPage parse_report_page(const std::string& html) {
  auto element = [&html](const std::string& open) {
    const std::size_t a = html.find(open);
    EXPECT_NE(a, std::string::npos) << open;
    if (a == std::string::npos) return std::string();
    const std::size_t start = a + open.size();
    const std::size_t end = html.find("</script>", start);
    return html.substr(start, end - start);
  };
  ReportPage page;
  page.meta = nlohmann::json::parse(element("<script type=\"application/json\" id=\"kr-meta\">"));
  page.data = report::base64_decode(element("<script type=\"application/octet-stream\" id=\"kr-data\">"));
  page.script = element("<script>\n");
  return page;
}

}  // namespace kinrepair::testing
