// Inputs for the browser test of the HTML report: a take, a stand-in "repair" of it and a
// hand-made repair report JSON, until `kinrepair repair` exists. The stand-in fills every gap
// shorter than 2 s by linear interpolation and replaces two stretches of valid data (as a repair
// would replace detected bad samples), so that the page has every kind of interval to show.
//   report_fixture take IN.c3d OUT_PREFIX              -> OUT_PREFIX.repaired.c3d, OUT_PREFIX.json
//   report_fixture wide FRAMES MARKERS OUT_PREFIX      -> also OUT_PREFIX.c3d (the walker, widened)
//   report_fixture compare INPUT PLAIN REVIEWED MARKER FIRST LAST
//       -> JSON on stdout: whether REVIEWED's samples of MARKER on frames FIRST..LAST are INPUT's bit for
//          bit (coordinates and residual), whether every other sample is PLAIN's, and how many samples
//          REVIEWED and PLAIN differ in, inside and outside those frames (the review loop's check)
#include <cstdio>
#include <cstring>
#include <string>

#include <nlohmann/json.hpp>

#include "kinrepair/core/error.h"
#include "kinrepair/core/file_io.h"
#include "kinrepair/io/c3d.h"
#include "kinrepair/synth/walker.h"

using namespace kinrepair;
using nlohmann::json;

namespace {

// The walker with `markers` markers: copies of its own, shifted sideways.
MarkerTake wide_walker(int frames, int markers) {
  synth::WalkerOptions options;
  options.frames = frames;
  const MarkerTake base = synth::make_walker_take(options);
  MarkerTake take(frames, markers);
  take.rate = base.rate;
  take.source_units = "mm";
  for (int m = 0; m < markers; ++m) {
    const int b = m % base.num_markers(), copy = m / base.num_markers();
    take.labels[m] = copy == 0 ? base.labels[b] : base.labels[b] + "_" + std::to_string(copy);
    for (int f = 0; f < frames; ++f)
      if (base.valid(f, b)) take.set(f, m, base.position(f, b) + Eigen::Vector3d(0.8 * copy, 0, 0));
  }
  return take;
}

void linear_fill(MarkerTake& take, int m, int first, int last) {
  const Eigen::Vector3d a = take.position(first - 1, m), b = take.position(last + 1, m);
  for (int f = first; f <= last; ++f) {
    const double t = static_cast<double>(f - first + 1) / (last - first + 2);
    take.set(f, m, (1 - t) * a + t * b);
  }
}

json stand_in_repair(const MarkerTake& original, MarkerTake& repaired, const std::string& input,
                     const std::string& output) {
  json intervals = json::array();
  const int max_gap = static_cast<int>(2 * original.rate);
  int filled = 0;
  for (int m = 0; m < original.num_markers(); ++m) {
    for (const Gap& g : find_gaps(original, m)) {
      if (g.first == 0 || g.last == original.num_frames() - 1 || g.length() > max_gap) continue;
      linear_fill(repaired, m, g.first, g.last);
      filled += g.length();
      intervals.push_back({{"marker", original.labels[m]}, {"first", g.first}, {"last", g.last},
                           {"reason", "missing"}, {"fill", "linear (test stand-in)"}});
    }
  }
  // Six stretches of valid samples "detected bad" and replaced, spread over the take.
  int replaced = 0;
  for (int m = 0; m < original.num_markers() && replaced < 6; m += 5) {
    const int first = (replaced + 1) * original.num_frames() / 8, last = first + 30;
    bool all_valid = true;
    for (int f = first - 1; f <= last + 1; ++f) all_valid = all_valid && f >= 1 && f + 1 < original.num_frames() && original.valid(f, m);
    if (!all_valid) continue;
    linear_fill(repaired, m, first, last);
    for (int f = first; f <= last; ++f) repaired.position(f, m).z() += 0.01;
    filled += last - first + 1;
    intervals.push_back({{"marker", original.labels[m]}, {"first", first}, {"last", last},
                         {"reason", replaced % 2 == 0 ? "joint-disagreement" : "far-from-reference"},
                         {"fill", "linear (test stand-in)"}});
    ++replaced;
  }
  return {{"format", "kinrepair-repair-report"},
          {"version", 1},
          {"input", input},
          {"output", output},
          {"frames", original.num_frames()},
          {"markers", original.num_markers()},
          {"rate", original.rate},
          {"first_frame", original.first_frame},
          {"intervals", intervals},
          {"summary",
           {{"input_solve_rms_mm", 14.2}, {"output_solve_rms_mm", 6.1}, {"intervals", intervals.size()},
            {"filled_samples", filled}, {"seconds", 0.0}}},
          {"settings", {{"method", "hand-made stand-in for the browser test"}, {"max_gap_frames", max_gap}}}};
}

void write_outputs(c3d::C3dFile file, const MarkerTake& original, const std::string& input, const std::string& prefix) {
  MarkerTake repaired = original;
  const json report = stand_in_repair(original, repaired, input, prefix + ".repaired.c3d");
  c3d::replace_points(file, repaired);
  c3d::write(prefix + ".repaired.c3d", file, {input});
  write_file_atomically(prefix + ".json", report.dump(1) + "\n", {input});
  std::printf("%s: %zu intervals\n", prefix.c_str(), report["intervals"].size());
}

json compare(const std::string& input, const std::string& plain, const std::string& reviewed, const std::string& marker,
             int first, int last) {
  const c3d::C3dFile in = c3d::read(input), a = c3d::read(plain), b = c3d::read(reviewed);
  if (a.points.xyz.size() != in.points.xyz.size() || b.points.xyz.size() != in.points.xyz.size())
    throw Error("compare: the three takes differ in shape");
  const MarkerTake labels = c3d::to_marker_take(in);
  const int m = labels.find_marker(marker);
  if (m < 0) throw Error("compare: no marker " + marker);
  const int point = labels.source_point(m);
  auto same = [](const c3d::C3dFile& x, const c3d::C3dFile& y, std::size_t i) {
    return std::memcmp(&x.points.xyz[3 * i], &y.points.xyz[3 * i], 3 * sizeof(float)) == 0 &&
           std::memcmp(&x.points.residual[i], &y.points.residual[i], sizeof(float)) == 0;
  };
  bool interval_is_input = true, rest_is_plain = true;
  long differing = 0, differing_outside = 0;
  for (int f = 0; f < in.points.frames; ++f)
    for (int p = 0; p < in.points.points; ++p) {
      const std::size_t i = in.points.index(f, p);
      const bool inside = p == point && f >= first && f <= last;
      if (inside) interval_is_input = interval_is_input && same(b, in, i);
      else rest_is_plain = rest_is_plain && same(b, a, i);
      if (!same(a, b, i)) ++(inside ? differing : differing_outside);
    }
  return {{"interval_is_input", interval_is_input}, {"rest_is_plain", rest_is_plain}, {"differing", differing},
          {"differing_outside", differing_outside}};
}

}  // namespace

int main(int argc, char** argv) {
  try {
    const std::string mode = argc > 1 ? argv[1] : "";
    if (mode == "take" && argc == 4) {
      const c3d::C3dFile file = c3d::read(argv[2]);
      write_outputs(file, c3d::to_marker_take(file), argv[2], argv[3]);
    } else if (mode == "wide" && argc == 5) {
      const MarkerTake take = wide_walker(std::stoi(argv[2]), std::stoi(argv[3]));
      const std::string prefix = argv[4];
      const c3d::C3dFile file = c3d::from_marker_take(take);
      c3d::write(prefix + ".c3d", file);
      write_outputs(c3d::read(prefix + ".c3d"), c3d::to_marker_take(c3d::read(prefix + ".c3d")), prefix + ".c3d", prefix);
    } else if (mode == "compare" && argc == 8) {
      std::printf("%s\n", compare(argv[2], argv[3], argv[4], argv[5], std::stoi(argv[6]), std::stoi(argv[7])).dump().c_str());
    } else {
      std::fprintf(stderr, "usage: report_fixture take IN.c3d OUT_PREFIX | wide FRAMES MARKERS OUT_PREFIX | compare INPUT "
                           "PLAIN REVIEWED MARKER FIRST LAST\n");
      return 2;
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "report_fixture: %s\n", e.what());
    return 1;
  }
  return 0;
}
