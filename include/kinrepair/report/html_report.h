// The HTML report: one self-contained page showing a take and what a repair did to it.
//
// The page (web/, bundled with three.js into one script that the build embeds in the library)
// has a 3D player of the markers (original vs repaired, filled samples coloured by reason, the
// solved skeleton), a timeline of every marker, trajectory plots and a summary. It loads nothing
// from the network. Its data are encoded compactly (src/report/encoding.h, internal): 100 markers x 20,000
// frames with a repair gives about 10 MB. See docs/report.md.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "kinrepair/core/marker_take.h"
#include "kinrepair/skeleton/skeleton.h"
#include "kinrepair/subject/subject.h"

namespace kinrepair {

// A solved skeleton as the page draws it: lab positions of every joint per frame.
struct SkeletonTrack {
  std::vector<std::string> names;       // one per joint
  std::vector<int> parents;             // parent joint index, -1 for a root (parents come first)
  int frames = 0;
  std::vector<Eigen::Vector3d> positions;  // frame-major, frames * names.size(), metres, lab frame

  int num_joints() const { return static_cast<int>(names.size()); }
};

// Forward kinematics of `motion` on `skeleton`, mapped to the lab by `lab` (skeleton units ->
// metres). End sites become extra joints named "<joint>.end" so that leaf bones are drawn.
// Throws kinrepair::Error when the motion does not fit the skeleton.
SkeletonTrack skeleton_track(const Skeleton& skeleton, const Motion& motion, const LabTransform& lab);
// The same with the subject's skeleton and lab transform.
SkeletonTrack skeleton_track(const Subject& subject, const Motion& motion);

struct ReportInput {
  MarkerTake original;                   // the take as it came in
  std::optional<MarkerTake> repaired;    // the same take after repair (same frames and markers)
  // The text of the repair command's JSON ("kinrepair-repair-report" v1: intervals, summary, settings).
  // Without it, intervals are the samples that differ between original and repaired (or, with
  // no repaired take, the gaps of the original).
  std::optional<std::string> repair_report_json;
  std::optional<SkeletonTrack> skeleton;  // may have other frame counts than the take
  std::string title;                     // page title; empty: "kinrepair report"
  std::string original_name;             // file names shown in the summary
  std::string repaired_name;
  std::string settings_json = "{}";  // a JSON object as text: extra key/value pairs shown in the summary
};

// The whole page as text. Throws kinrepair::Error when the repaired take or the skeleton does not
// fit the original, a coordinate is not finite, or repair_report_json (not a JSON object) or
// settings_json (not JSON) cannot be read.
std::string format_html_report(const ReportInput& input);

// format_html_report + write_file_atomically (refuses to overwrite any of `inputs`).
void write_html_report(const std::filesystem::path& path, const ReportInput& input,
                       const std::vector<std::filesystem::path>& inputs = {});

}  // namespace kinrepair
