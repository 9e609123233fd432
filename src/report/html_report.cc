#include "kinrepair/report/html_report.h"

#include <algorithm>
#include <cmath>

#include <nlohmann/json.hpp>

#include "core/json_text.h"
#include "kinrepair/core/error.h"
#include "kinrepair/core/file_io.h"
#include "kinrepair/core/runs.h"
#include "kinrepair/core/text.h"
#include "report/encoding.h"
#include "kinrepair/skeleton/forward_kinematics.h"
#include "web_bundle.h"

namespace kinrepair {
namespace {

using nlohmann::json;
using report::append_track;
using report::kPositionQuantum;
using report::run_lengths;

std::string html_escape(std::string_view s) {
  std::string out;
  for (const char c : s) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      default: out.push_back(c);
    }
  }
  return out;
}

// JSON text that can sit inside <script>: "</" would end the element, "<!--" would confuse it.
std::string script_safe_json(const json& j) {
  const std::string text = dump_json(j);  // file text not UTF-8: \xNN (core/text.h)
  std::string out;
  out.reserve(text.size());
  for (std::size_t i = 0; i < text.size(); ++i) {
    if (text[i] == '<') {
      out += "\\u003c";  // only ever inside JSON strings
    } else {
      out.push_back(text[i]);
    }
  }
  return out;
}

std::vector<std::uint8_t> valid_column(const MarkerTake& take, int m) {
  std::vector<std::uint8_t> v(static_cast<std::size_t>(take.num_frames()));
  for (int f = 0; f < take.num_frames(); ++f) v[f] = take.valid(f, m) ? 1 : 0;
  return v;
}

// Samples of the repaired take that the page must carry: valid and not the original sample.
std::vector<std::uint8_t> changed_column(const MarkerTake& original, const MarkerTake& repaired, int m) {
  std::vector<std::uint8_t> v(static_cast<std::size_t>(original.num_frames()));
  for (int f = 0; f < original.num_frames(); ++f) {
    if (!repaired.valid(f, m)) continue;
    const bool same = original.valid(f, m) &&
                      (original.position(f, m) - repaired.position(f, m)).cwiseAbs().maxCoeff() < 0.5 * kPositionQuantum;
    v[f] = same ? 0 : 1;
  }
  return v;
}

// Coordinates of marker m at the frames where mask is set, axis by axis.
void append_marker(std::string& out, const MarkerTake& take, int m, const std::vector<std::uint8_t>& mask) {
  std::vector<double> values;
  for (int axis = 0; axis < 3; ++axis) {
    values.clear();
    for (int f = 0; f < take.num_frames(); ++f)
      if (mask[f]) values.push_back(take.position(f, m)[axis]);
    append_track(out, values.data(), values.size(), 1, kPositionQuantum);
  }
}

json interval_json(int marker, const std::string& label, int first, int last, const std::string& reason,
                   const std::string& fill) {
  return {{"marker", marker}, {"label", label}, {"first", first}, {"last", last}, {"reason", reason}, {"fill", fill}};
}

// Runs [first, last] of set entries of a mask.
std::vector<FrameRun> runs_of(const std::vector<std::uint8_t>& mask) {
  return find_runs(static_cast<int>(mask.size()), [&](int f) { return mask[static_cast<std::size_t>(f)] != 0; });
}

json parse_json_text(const std::string& text, const char* what) {
  try {
    return json::parse(text);
  } catch (const json::exception& e) {
    throw Error(std::string("report: ") + what + " is not JSON: " + e.what());
  }
}

std::string string_field(const json& j, const char* key, const std::string& fallback) {
  const auto it = j.find(key);
  return it != j.end() && it->is_string() ? it->get<std::string>() : fallback;
}

}  // namespace

SkeletonTrack skeleton_track(const Skeleton& skeleton, const Motion& motion, const LabTransform& lab) {
  if (motion.num_channels != skeleton.num_channels())
    throw Error("skeleton track: the motion has " + std::to_string(motion.num_channels) + " channels, the skeleton " +
                std::to_string(skeleton.num_channels()));
  SkeletonTrack track;
  const int nj = skeleton.num_joints();
  for (int j = 0; j < nj; ++j) {
    track.names.push_back(skeleton.joint(j).name);
    track.parents.push_back(skeleton.joint(j).parent);
  }
  for (int j = 0; j < nj; ++j) {
    if (!skeleton.joint(j).end_site) continue;
    track.names.push_back(skeleton.joint(j).name + ".end");
    track.parents.push_back(j);
  }
  const int total = track.num_joints();
  track.frames = motion.num_frames;
  track.positions.resize(static_cast<std::size_t>(track.frames) * total);
  std::vector<RigidTransform> globals(static_cast<std::size_t>(nj));
  std::vector<Eigen::Vector3d> ends(static_cast<std::size_t>(skeleton.num_end_sites()));
  for (int f = 0; f < motion.num_frames; ++f) {
    forward_kinematics(skeleton, motion.frame(f), globals.data());
    end_site_positions(skeleton, globals.data(), ends.data());
    Eigen::Vector3d* out = track.positions.data() + static_cast<std::size_t>(f) * total;
    for (int j = 0; j < nj; ++j) out[j] = lab.to_lab(globals[j].translation);
    for (std::size_t e = 0; e < ends.size(); ++e) out[nj + e] = lab.to_lab(ends[e]);
  }
  return track;
}

SkeletonTrack skeleton_track(const Subject& subject, const Motion& motion) {
  return skeleton_track(subject.skeleton, motion, subject.lab);
}

std::string format_html_report(const ReportInput& input) {
  const MarkerTake& take = input.original;
  const int nf = take.num_frames(), nm = take.num_markers();
  if (static_cast<int>(take.labels.size()) != nm)
    throw Error("report: the take has " + std::to_string(nm) + " markers but " + std::to_string(take.labels.size()) +
                " labels");
  const MarkerTake* repaired = input.repaired ? &*input.repaired : nullptr;
  if (repaired && (repaired->num_frames() != nf || repaired->num_markers() != nm))
    throw Error("report: the repaired take has " + std::to_string(repaired->num_frames()) + " frames x " +
                std::to_string(repaired->num_markers()) + " markers, the original " + std::to_string(nf) + " x " +
                std::to_string(nm));

  json meta;
  meta["format"] = "kinrepair-html-report";
  meta["version"] = 1;
  meta["generator"] = std::string("kinrepair ") + KINREPAIR_VERSION;
  meta["title"] = input.title.empty() ? "kinrepair report" : input.title;
  meta["take"] = {{"name", input.original_name}, {"frames", nf},          {"markers", nm},
                  {"rate", take.rate},           {"first_frame", take.first_frame},
                  {"units", take.source_units},  {"gap_rule", take.gap_rule}};
  meta["repaired_name"] = input.repaired_name;
  meta["quantum"] = kPositionQuantum;
  meta["labels"] = take.labels;
  json warnings = json::array();

  // Binary part: original samples, repaired samples that differ, skeleton joints.
  std::string data;
  json streams = json::object();
  std::vector<std::vector<std::uint8_t>> valid(static_cast<std::size_t>(nm));
  json valid_runs = json::array();
  for (int m = 0; m < nm; ++m) {
    valid[m] = valid_column(take, m);
    valid_runs.push_back(run_lengths(valid[m]));
    append_marker(data, take, m, valid[m]);
  }
  meta["valid"] = std::move(valid_runs);
  streams["original"] = {0, data.size()};

  std::vector<std::vector<std::uint8_t>> changed(static_cast<std::size_t>(nm));
  if (repaired) {
    const std::size_t start = data.size();
    json rvalid = json::array(), rchanged = json::array();
    for (int m = 0; m < nm; ++m) {
      changed[m] = changed_column(take, *repaired, m);
      rvalid.push_back(run_lengths(valid_column(*repaired, m)));
      rchanged.push_back(run_lengths(changed[m]));
      append_marker(data, *repaired, m, changed[m]);
    }
    meta["repaired"] = {{"valid", std::move(rvalid)}, {"changed", std::move(rchanged)}};
    streams["repaired"] = {start, data.size() - start};
  } else {
    meta["repaired"] = nullptr;
  }

  if (input.skeleton) {
    const SkeletonTrack& s = *input.skeleton;
    const int nj = s.num_joints();
    if (static_cast<int>(s.parents.size()) != nj ||
        s.positions.size() != static_cast<std::size_t>(s.frames) * static_cast<std::size_t>(nj))
      throw Error("report: the skeleton track's names, parents and positions disagree in size");
    for (int j = 0; j < nj; ++j)
      if (s.parents[j] >= j || s.parents[j] < -1)
        throw Error("report: skeleton joint " + s.names[j] + " has parent " + std::to_string(s.parents[j]) +
                    " (parents must come first)");
    const std::size_t start = data.size();
    for (int j = 0; j < nj; ++j)
      for (int axis = 0; axis < 3; ++axis)
        append_track(data, s.positions.empty() ? nullptr : s.positions[j].data() + axis, static_cast<std::size_t>(s.frames),
                     static_cast<std::size_t>(3 * nj), kPositionQuantum);
    meta["skeleton"] = {{"names", s.names}, {"parents", s.parents}, {"frames", s.frames}};
    streams["skeleton"] = {start, data.size() - start};
    if (s.frames != nf)
      warnings.push_back("the solved skeleton has " + std::to_string(s.frames) + " frames, the take " +
                         std::to_string(nf));
  } else {
    meta["skeleton"] = nullptr;
  }
  meta["streams"] = std::move(streams);

  // Intervals: the repair's own list, else what differs, else the gaps.
  json intervals = json::array();
  if (input.repair_report_json) {
    const json r = parse_json_text(*input.repair_report_json, "the repair report");
    if (!r.is_object()) throw Error("report: the repair report is not a JSON object");
    json rest = r;
    rest.erase("intervals");
    rest.erase("left_intervals");
    meta["report"] = std::move(rest);
    meta["intervals_source"] = "report";
    // The repair's intervals, then those it left as they were (below --min-confidence or rejected: "left"
    // says why), each with its confidence and evidence when the repair gave them.
    auto add_from = [&](const char* key) {
      const auto it = r.find(key);
      if (it != r.end() && it->is_array()) {
        for (const json& iv : *it) {
          const std::string label = iv.is_object() ? string_field(iv, "marker", "") : "";
          const int m = label.empty() ? -1 : take.find_marker(label);
          if (m < 0 || !iv.contains("first") || !iv.contains("last") || !iv["first"].is_number_integer() ||
              !iv["last"].is_number_integer()) {
            warnings.push_back("repair report interval " + iv.dump() + " does not name a marker of the take and frames");
            continue;
          }
          const int first = std::max(0, iv["first"].get<int>()), last = std::min(nf - 1, iv["last"].get<int>());
          if (first > last) {
            warnings.push_back("repair report interval " + iv.dump() + " lies outside the take");
            continue;
          }
          json o = interval_json(m, take.labels[m], first, last, string_field(iv, "reason", "unknown"),
                                 string_field(iv, "fill", "unknown"));
          if (const auto c = iv.find("confidence"); c != iv.end() && c->is_number()) o["confidence"] = *c;
          if (const auto e = iv.find("evidence"); e != iv.end() && e->is_array()) o["evidence"] = *e;
          if (const auto p = iv.find("partners"); p != iv.end() && p->is_array()) o["partners"] = *p;
          if (const auto d = iv.find("decision"); d != iv.end() && (*d == "accept" || *d == "reject")) o["decision"] = *d;
          if (std::string(key) == "left_intervals") o["left"] = string_field(iv, "why", "left");
          intervals.push_back(std::move(o));
        }
      } else if (it != r.end()) {
        warnings.push_back(std::string("repair report: \"") + key + "\" is not an array");
      }
    };
    add_from("intervals");
    add_from("left_intervals");
  } else if (repaired) {
    meta["report"] = nullptr;
    meta["intervals_source"] = "difference";
    for (int m = 0; m < nm; ++m) {
      for (const auto& [first, last] : runs_of(changed[m])) {
        bool any_valid = false;
        for (int f = first; f <= last && !any_valid; ++f) any_valid = take.valid(f, m);
        intervals.push_back(interval_json(m, take.labels[m], first, last, any_valid ? "modified" : "missing", "unknown"));
      }
      std::vector<std::uint8_t> removed(static_cast<std::size_t>(nf));
      for (int f = 0; f < nf; ++f) removed[f] = take.valid(f, m) && !repaired->valid(f, m);
      for (const auto& [first, last] : runs_of(removed))
        intervals.push_back(interval_json(m, take.labels[m], first, last, "removed", "none"));
    }
  } else {
    meta["report"] = nullptr;
    meta["intervals_source"] = "gaps";
    for (int m = 0; m < nm; ++m)
      for (const Gap& g : find_gaps(take, m))
        intervals.push_back(interval_json(m, take.labels[m], g.first, g.last, "missing", "none"));
  }
  std::stable_sort(intervals.begin(), intervals.end(), [](const json& a, const json& b) {
    return a["first"].get<int>() != b["first"].get<int>() ? a["first"].get<int>() < b["first"].get<int>()
                                                          : a["marker"].get<int>() < b["marker"].get<int>();
  });
  meta["intervals"] = std::move(intervals);
  meta["settings"] = parse_json_text(input.settings_json, "the settings");
  meta["warnings"] = std::move(warnings);

  const std::string_view script = report::web_bundle_js();
  const std::string title = html_escape(printable_utf8(meta["title"].get<std::string>()));
  std::string html;
  html.reserve(data.size() * 4 / 3 + script.size() + 4096);
  html += "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n";
  html += "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n";
  html += "<meta name=\"generator\" content=\"kinrepair\">\n<title>" + title + "</title>\n</head>\n<body>\n";
  html += "<div id=\"kr-app\"><noscript>This report needs JavaScript.</noscript></div>\n";
  html += "<script type=\"application/json\" id=\"kr-meta\">" + script_safe_json(meta) + "</script>\n";
  html += "<script type=\"application/octet-stream\" id=\"kr-data\">";
  html += report::base64_encode(data);
  html += "</script>\n<script>\n";
  html += script;
  html += "\n</script>\n</body>\n</html>\n";
  return html;
}

void write_html_report(const std::filesystem::path& path, const ReportInput& input,
                       const std::vector<std::filesystem::path>& inputs) {
  write_file_atomically(path, format_html_report(input), inputs);
}

}  // namespace kinrepair
