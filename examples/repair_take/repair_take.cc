// Reads a C3D take, repairs its markers with kinrepair and writes the repaired C3D (docs/library.md).
//   repair_take broken.c3d repaired.c3d
#include <cstdio>
#include <exception>

#include "kinrepair/calibrate/subject_for_take.h"
#include "kinrepair/io/c3d.h"
#include "kinrepair/repair/repair.h"

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: %s IN.c3d OUT.c3d\n", argv[0]);
    return 2;
  }
  namespace kr = kinrepair;
  try {
    kr::c3d::C3dFile file = kr::c3d::read(argv[1]);
    kr::c3d::TakeOptions markers_only;  // the markers, not the model outputs or unlabelled points
    markers_only.markers_only = true;
    const kr::MarkerTake take = kr::c3d::to_marker_take(file, markers_only);  // metres + validity mask
    // The subject: the best-fitting built-in template calibrated to the take, or the automatic subject.
    const kr::SubjectChoice choice = kr::choose_subject(take, {}, argv[1]);
    const kr::RepairResult result = kr::repair_take(choice.subject, take);
    // Only the repaired samples change; every other point, parameter, analog sample and event stays.
    kr::c3d::replace_points(file, result.repaired, {}, &result.changed);
    kr::c3d::write(argv[2], file, {argv[1]});
    std::printf("%s: %zu intervals repaired, subject %s\n", argv[2], result.intervals.size(), choice.how.c_str());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
  return 0;
}
