// The Python module kinrepair (docs/python.md): takes as numpy arrays over the library's own storage,
// and the CLI's commands as functions with the CLI's option names as keyword arguments.
//
// A Take holds the markers (MarkerTake, the algorithms' view) and the file they came from (C3D or TRC),
// shared and never changed: writing puts the markers back into a copy of it, so every other point,
// parameter, analog sample and event is written as read, as the CLI does. Long calls release the GIL;
// library errors become kinrepair.Error with .file, .place and .message.
#include <pybind11/functional.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <algorithm>
#include <cmath>
#include <exception>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "core/json_text.h"
#include "eval/report_json.h"
#include "kinrepair/calibrate/from_markers.h"
#include "kinrepair/calibrate/inputs.h"
#include "kinrepair/calibrate/subject_for_take.h"
#include "kinrepair/calibrate/template.h"
#include "kinrepair/core/error.h"
#include "kinrepair/core/file_io.h"
#include "kinrepair/core/marker_take.h"
#include "kinrepair/corrupt/corrupt.h"
#include "kinrepair/eval/evaluate.h"
#include "kinrepair/eval/methods.h"
#include "kinrepair/fill/fill.h"
#include "kinrepair/io/bvh.h"
#include "kinrepair/io/c3d.h"
#include "kinrepair/io/convert.h"
#include "kinrepair/io/file_info.h"
#include "kinrepair/io/gltf.h"
#include "kinrepair/io/point_roles.h"
#include "kinrepair/io/trc.h"
#include "kinrepair/neural/model.h"
#include "kinrepair/neural/model_fit.h"
#include "kinrepair/neural/neural_reference.h"
#include "kinrepair/repair/decisions.h"
#include "kinrepair/repair/invented.h"
#include "kinrepair/repair/max_gap.h"
#include "kinrepair/repair/refusals.h"
#include "kinrepair/repair/repair.h"
#include "kinrepair/repair/report.h"
#include "kinrepair/repair/subject_fit.h"
#include "kinrepair/skeleton/forward_kinematics.h"
#include "kinrepair/solve/solver.h"
#include "kinrepair/subject/subject.h"

namespace py = pybind11;
namespace fs = std::filesystem;
using namespace kinrepair;

namespace {

// kinrepair.Error, made in PYBIND11_MODULE.
PyObject* g_error_type = nullptr;

// Raises kinrepair.Error(text) with .file, .place and .message (None where the error names none).
void raise_error(const std::string& text, py::object file, py::object place, const std::string& message) {
  py::object type = py::reinterpret_borrow<py::object>(g_error_type);
  py::object e = type(text);
  e.attr("file") = std::move(file);
  e.attr("place") = std::move(place);
  e.attr("message") = message;
  PyErr_SetObject(g_error_type, e.ptr());
}

// A take: the markers and the file they came from (see the file comment).
struct Take {
  MarkerTake markers;
  std::string format;  // "c3d", "trc", or "" for a take made in Python
  std::string path;    // the file read ("" when made in Python)
  std::shared_ptr<const c3d::C3dFile> c3d;
  std::shared_ptr<const trc::TrcFile> trc;
  std::vector<std::uint8_t> filled;  // a repair's changed samples: marked filled in a C3D (residual 0)
  std::vector<Warning> warnings;     // of the read
  std::optional<Truth> truth;        // corrupt: what was broken
};

std::string where_text(const Warning& w) {
  const std::string where = w.where.to_string();
  return where.empty() ? w.message : where + ": " + w.message;
}

Take read_take(const std::string& path) {
  Take t;
  t.path = path;
  Diagnostics diag;
  const FileFormat format = detect_format(path);
  if (format == FileFormat::kC3d) {
    auto file = std::make_shared<c3d::C3dFile>(c3d::read(path, &diag));
    c3d::TakeOptions markers_only;
    markers_only.markers_only = true;
    t.markers = c3d::to_marker_take(*file, markers_only, &diag);
    t.c3d = std::move(file);
    t.format = "c3d";
  } else if (format == FileFormat::kTrc) {
    auto file = std::make_shared<trc::TrcFile>(trc::read(path, &diag));
    t.markers = marker_columns(file->take);
    t.trc = std::move(file);
    t.format = "trc";
  } else if (format == FileFormat::kUnknown) {
    std::error_code ec;
    if (!fs::exists(path, ec)) throw FileError(path, {}, "cannot open the file: it does not exist");
    throw Error(path + ": not a C3D or TRC file");
  } else {
    throw Error(path + ": a " + std::string(format_name(format)) + " file holds a skeleton, not markers: " +
                "kinrepair.read reads C3D and TRC");
  }
  t.warnings = std::move(diag.warnings);
  return t;
}

std::string lower_extension(const std::string& path) {
  std::string e = fs::path(path).extension().string();
  for (char& c : e) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return e;
}

// Every point of the file the take came from, with the take's markers put back (TRC, or C3D to TRC).
MarkerTake all_points(const Take& t) {
  if (t.c3d) {
    MarkerTake all = c3d::to_marker_take(*t.c3d);
    put_columns(all, t.markers);
    return all;
  }
  if (t.trc) {
    MarkerTake all = t.trc->take;
    put_columns(all, t.markers);
    return all;
  }
  return t.markers;
}

// The bytes of the take written as `path`'s format (.c3d or .trc), as the CLI's repair and fill write them.
std::string serialize_take(const Take& t, const std::string& path) {
  const std::string ext = lower_extension(path);
  if (ext == ".c3d") {
    if (t.c3d) {
      c3d::C3dFile file = *t.c3d;
      c3d::replace_points(file, t.markers, {}, t.filled.empty() ? nullptr : &t.filled);
      return c3d::serialize(file);
    }
    return c3d::serialize(c3d::from_marker_take(all_points(t)));
  }
  if (ext == ".trc") {
    trc::TrcFile file;
    if (t.trc) {
      file = *t.trc;
      put_columns(file.take, t.markers);
    } else {
      file = trc::from_marker_take(all_points(t));
    }
    if (file.file_name.empty()) file.file_name = fs::path(path).filename().string();
    return trc::serialize(file);
  }
  throw Error(path + ": kinrepair.write writes .c3d or .trc files");
}

// A numpy view of a vector's storage, kept alive by `owner` (the Python object holding it).
template <typename T>
py::array view(py::dtype dtype, std::vector<py::ssize_t> shape, std::vector<py::ssize_t> strides, T* data,
               py::handle owner, bool writeable) {
  py::array a(dtype, std::move(shape), std::move(strides), data, owner);
  if (!writeable) py::detail::array_proxy(a.ptr())->flags &= ~py::detail::npy_api::NPY_ARRAY_WRITEABLE_;
  return a;
}

py::object parameter_value(const c3d::Parameter& p) {
  if (p.type == c3d::ParameterType::kChar) {
    if (p.dimensions.size() <= 1) return py::str(p.as_string(0));
    return py::cast(p.strings());
  }
  const bool is_float = p.type == c3d::ParameterType::kFloat;
  if (p.dimensions.empty()) return is_float ? py::object(py::float_(p.as_number(0))) : py::object(py::int_(p.as_int(0)));
  // The file's column-major dimensions d0, d1, ... are numpy's C-order shape (..., d1, d0).
  std::vector<py::ssize_t> shape(p.dimensions.rbegin(), p.dimensions.rend());
  const std::size_t n = p.element_count();
  if (is_float) {
    py::array_t<double> a(shape);
    double* out = a.mutable_data();
    for (std::size_t i = 0; i < n; ++i) out[i] = p.as_number(i);
    return a;
  }
  py::array_t<std::int64_t> a(shape);
  std::int64_t* out = a.mutable_data();
  for (std::size_t i = 0; i < n; ++i) out[i] = p.as_int(i);
  return a;
}

py::dict c3d_parameters(const c3d::C3dFile& file) {
  py::dict groups;
  for (const c3d::Group& g : file.groups) {
    py::dict params;
    for (const c3d::Parameter& p : g.parameters) params[py::str(p.name)] = parameter_value(p);
    groups[py::str(g.name)] = params;
  }
  return groups;
}

py::dict trc_header(const trc::TrcFile& f) {
  py::dict d;
  d["PathFileType"] = f.path_file_type;
  d["CoordinateFormat"] = f.coordinate_format;
  d["FileName"] = f.file_name;
  d["DataRate"] = f.data_rate;
  d["CameraRate"] = f.camera_rate ? py::object(py::float_(*f.camera_rate)) : py::none();
  d["NumFrames"] = f.num_frames ? py::object(py::int_(*f.num_frames)) : py::none();
  d["NumMarkers"] = f.num_markers ? py::object(py::int_(*f.num_markers)) : py::none();
  d["Units"] = f.units;
  d["OrigDataRate"] = f.orig_data_rate ? py::object(py::float_(*f.orig_data_rate)) : py::none();
  d["OrigDataStartFrame"] = f.orig_data_start_frame ? py::object(py::int_(*f.orig_data_start_frame)) : py::none();
  d["OrigNumFrames"] = f.orig_num_frames ? py::object(py::int_(*f.orig_num_frames)) : py::none();
  for (const auto& [key, value] : f.extra_header) d[py::str(key)] = value;
  return d;
}

py::object json_to_python(const std::string& text) { return py::module_::import("json").attr("loads")(text); }

// A ProgressCallback that calls a Python callable with (done, total) under the GIL. The library's
// hooks must not throw: the first Python exception is kept and raised after the call (rethrow()).
// The hook holds the callable as a borrowed pointer (this object owns it through the call): the library
// copies and drops hooks with the GIL released, where no Python reference count may change.
struct PyProgress {
  py::object callable;
  std::shared_ptr<std::exception_ptr> failure = std::make_shared<std::exception_ptr>();

  ProgressCallback callback() const {
    if (callable.is_none()) return {};
    PyObject* f = callable.ptr();
    auto failed = failure;
    return [f, failed](std::int64_t done, std::int64_t total) {
      py::gil_scoped_acquire gil;
      if (*failed) return;
      try {
        const py::handle callable(f);
        callable(done, total);
      } catch (...) {
        *failed = std::current_exception();
      }
    };
  }
  void rethrow() const {
    if (*failure) std::rethrow_exception(*failure);
  }
};

std::string path_text(const py::object& o) {
  if (o.is_none()) return "";
  return py::str(py::module_::import("os").attr("fspath")(o)).cast<std::string>();
}

// The subject for a take, chosen as the CLI's commands choose it (calibrate/subject_for_take.h).
SubjectChoice subject_choice(const Take& take, const py::object& subject, const std::string& template_name,
                             bool auto_subject, int threads) {
  if (!subject.is_none() && py::isinstance<Subject>(subject)) {
    SubjectChoice c;
    c.subject = subject.cast<Subject>();
    c.how = "subject given in Python";
    return c;
  }
  SubjectChoiceOptions so;
  so.subject_path = path_text(subject);
  so.template_name = template_name;
  so.force_auto = auto_subject;
  so.num_threads = threads;
  if ((!so.subject_path.empty() || auto_subject) && (!template_name.empty()))
    throw Error("give one of subject, template and auto_subject");
  py::gil_scoped_release release;
  return choose_subject(take.markers, so, take.path.empty() ? "take" : take.path);
}

// A motion as solve() gives it (defined below, with the other motion helpers).
py::dict motion_dict(const Skeleton& skeleton, const Motion& motion, const LabTransform* lab);

const char* kRepairDoc = R"(Repairs a take as `kinrepair repair` does (docs/repair.md) and returns the repaired take and the
report, the dict `kinrepair repair --json` writes. The keyword arguments are the CLI's options with
'-' as '_' (defaults as there):
  subject               a subject file (path) or a kinrepair.Subject; template: a built-in template to
                        calibrate ('cmu41', ...); auto_subject: the automatic subject; none of them: the
                        template that covers most of the take's markers, else the automatic subject
  blend                 'cubic' or 'quintic'
  joint_position_threshold (m), joint_rotation_threshold (deg), marker_threshold (m), padding (frames)
  refill_passes         re-solve and refill passes (0 faster)
  reference             'robust-solve', 'neural' or 'auto'
  gaps_only             fill missing samples only, never change a seen one
  no_evidence_rule      replace every sample detection marks (the paper's method)
  no_distance_constraint  leave the kinematic fills where the blend put them (docs/repair.md, step 8)
  markers, exclude      lists of labels: change only these / never these
  max_gap               leave longer gaps missing: frames (120) or seconds ('0.5s')
  allow_truncated       repair a truncated C3D's complete frames
  force_subject         repair with a subject that does not fit the take
  max_invented          refuse (kinrepair.Error) above this fraction of a track invented
  min_confidence        leave intervals below this confidence as they were
  decisions             a decisions file (the HTML report's 'Save decisions')
  threads               worker threads (0: all)
  output                the path the report names as "output" (the take is not written: kinrepair.write)
  progress              a callable progress(done, total), frames solved over the repair's solves
  final_solve           also return the final solve of the repaired markers, as a third value: solve()'s
                        dict, which write_bvh and write_gltf write as `repair --bvh` and `--gltf` do
The GIL is released while the repair runs. Raises kinrepair.Error as the CLI fails.
Example:
  repaired, report = kinrepair.repair(kinrepair.read('01_01.c3d'), template='cmu41')
  kinrepair.write(repaired, 'out.c3d')   # the bytes `kinrepair repair 01_01.c3d --template cmu41 -o out.c3d` writes)";

py::tuple py_repair(const Take& take, const py::object& subject, const std::string& template_name, bool auto_subject,
                 const std::string& blend, double joint_position_threshold, double joint_rotation_threshold,
                 double marker_threshold, int padding, int refill_passes, const std::string& reference,
                 bool gaps_only, bool no_evidence_rule, bool no_distance_constraint,
                 const std::vector<std::string>& markers,
                 const std::vector<std::string>& exclude, const py::object& max_gap, bool allow_truncated,
                 bool force_subject, const std::optional<double>& max_invented, double min_confidence,
                 const py::object& decisions_path_obj, int threads, const py::object& output_obj,
                 const py::object& progress, bool final_solve) {
  const std::string path = take.path.empty() ? "take" : take.path;
  // The steps and refusals of cmd_repair.cc's repair_one (repair/refusals.h), for one take.
  if (!allow_truncated) refuse_truncated_take(take.warnings, path);
  if (take.markers.num_frames() == 0) throw Error(path + ": the take has no frames");
  if (blend != "cubic" && blend != "quintic") throw Error("repair: blend is 'cubic' or 'quintic', not '" + blend + "'");
  if (reference != "robust-solve" && reference != "neural" && reference != "auto")
    throw Error("repair: reference is 'robust-solve', 'neural' or 'auto', not '" + reference + "'");
  if (max_invented && !(*max_invented >= 0.0 && *max_invented <= 1.0)) throw Error("repair: max_invented is 0-1");
  if (!(min_confidence >= 0.0 && min_confidence <= 1.0)) throw Error("repair: min_confidence is 0-1");
  if (refill_passes < 0 || threads < 0) throw Error("repair: refill_passes and threads are 0 or more");

  RepairOptions options;
  options.detect.joint_position_threshold_m = joint_position_threshold;
  options.detect.joint_rotation_threshold_deg = joint_rotation_threshold;
  options.detect.marker_distance_threshold_m = marker_threshold;
  options.fill.padding_frames = padding;
  options.refill_passes = refill_passes;
  options.gaps_only = gaps_only;
  if (no_evidence_rule) options.evidence.enabled = false;
  if (no_distance_constraint) options.fill.distance_constraint_max_spread_m = 0;
  options.only_markers = markers;
  options.exclude_markers = exclude;
  options.min_confidence = min_confidence;
  options.fill.blend = blend == "quintic" ? BlendKind::kQuintic : BlendKind::kCubic;
  if (!max_gap.is_none()) {
    const std::string text = py::isinstance<py::str>(max_gap) ? max_gap.cast<std::string>()
                                                               : std::to_string(max_gap.cast<long long>());
    parse_max_gap(text, options);
  }
  const std::string decisions_path = path_text(decisions_path_obj);
  std::optional<DecisionsFile> decisions;
  if (!decisions_path.empty()) decisions = read_decisions(decisions_path);

  const SubjectChoice choice = subject_choice(take, subject, template_name, auto_subject, threads);
  const Subject& s = choice.subject;
  options.run.num_threads = threads;
  if (decisions) {
    check_decisions_fit(*decisions, take.markers, decisions_path);
    options.decisions = decisions->decisions;
  }
  options.final_solve = true;  // the report's output solve, as `repair --json` has it

  std::unique_ptr<NeuralReference> neural;
  if (reference != "robust-solve") {
    std::string why;
    try {
      auto model = std::make_shared<const NeuralModel>(load_default_model("cmu41"));
      why = model_misfit(*model, s);
      if (why.empty()) neural = std::make_unique<NeuralReference>(model);
    } catch (const Error& e) {
      why = e.what();
    }
    if (!neural && reference == "neural") throw Error("--reference neural: " + why);
  }

  PyProgress hook{progress};
  options.run.progress = hook.callback();
  RepairResult r;
  {
    py::gil_scoped_release release;
    r = repair_take(s, take.markers, options, neural.get(), nullptr);
  }
  hook.rethrow();
  options.run.progress = nullptr;

  const std::string subject_path = py::isinstance<Subject>(subject) ? "" : path_text(subject);
  const SubjectFit fit = check_subject_fit(s, r.input_solve);
  if (!subject.is_none() && !force_subject)
    refuse_misfit_subject(fit, path, subject_path.empty() ? "the subject" : subject_path);
  if (max_invented) refuse_invented(summarize_repair(r, take.markers).invented, take.markers, *max_invented, path);

  RepairReportContext context;
  context.input_path = take.path;
  context.output_path = path_text(output_obj);
  context.subject = choice.how;
  context.subject_fit = fit;
  context.decisions_path = decisions_path;
  const std::string report = repair_report_json(r, take.markers, options, context);

  Take out;
  out.format = take.format;
  out.path = take.path;
  out.c3d = take.c3d;
  out.trc = take.trc;
  out.markers = std::move(r.repaired);
  out.filled = std::move(r.changed);
  if (!final_solve) return py::make_tuple(std::move(out), json_to_python(report));
  if (!r.final) throw Error(path + ": the repair made no final solve");
  py::dict motion = motion_dict(s.skeleton, r.final->motion, &s.lab);
  motion["subject"] = py::cast(s);
  motion["skeleton"] = py::cast(s.skeleton);
  return py::make_tuple(std::move(out), json_to_python(report), std::move(motion));
}

py::array take_positions(py::object self) {
  Take& t = self.cast<Take&>();
  MarkerTake& m = t.markers;
  static_assert(sizeof(Eigen::Vector3d) == 3 * sizeof(double), "Vector3d must be three packed doubles");
  const py::ssize_t markers = m.num_markers();
  return view(py::dtype::of<double>(), {m.num_frames(), markers, 3},
              {markers * py::ssize_t(sizeof(Eigen::Vector3d)), py::ssize_t(sizeof(Eigen::Vector3d)), py::ssize_t(sizeof(double))},
              m.positions().empty() ? nullptr : m.positions().front().data(), self, true);
}

py::array take_valid(py::object self) {
  Take& t = self.cast<Take&>();
  MarkerTake& m = t.markers;
  // numpy's bool is one byte of 0 or 1, as the mask is.
  return view(py::dtype("bool"), {m.num_frames(), m.num_markers()}, {py::ssize_t(m.num_markers()), 1},
              m.valid_mask().data(), self, true);
}

// A take made in Python from positions (frames x markers x 3, metres) and an optional validity mask.
Take make_take(py::array_t<double, py::array::c_style | py::array::forcecast> positions, py::object valid,
               std::vector<std::string> labels, double rate, int first_frame, std::string units) {
  if (positions.ndim() != 3 || positions.shape(2) != 3) throw Error("Take: positions must be frames x markers x 3");
  const int frames = static_cast<int>(positions.shape(0)), markers = static_cast<int>(positions.shape(1));
  if (labels.empty())
    for (int m = 0; m < markers; ++m) labels.push_back("M" + std::to_string(m + 1));
  if (static_cast<int>(labels.size()) != markers) throw Error("Take: one label per marker");
  Take t;
  t.markers.resize(frames, markers);
  const double* p = positions.data();
  std::vector<std::uint8_t> mask(static_cast<std::size_t>(frames) * markers, 1);
  if (!valid.is_none()) {
    auto v = py::array_t<bool, py::array::c_style | py::array::forcecast>::ensure(valid);
    if (!v || v.ndim() != 2 || v.shape(0) != frames || v.shape(1) != markers)
      throw Error("Take: valid must be frames x markers");
    for (std::size_t i = 0; i < mask.size(); ++i) mask[i] = v.data()[i] ? 1 : 0;
  }
  for (int f = 0; f < frames; ++f)
    for (int m = 0; m < markers; ++m) {
      const std::size_t i = static_cast<std::size_t>(f) * markers + m;
      t.markers.position(f, m) = Eigen::Vector3d(p[3 * i], p[3 * i + 1], p[3 * i + 2]);
      if (mask[i] && !(std::isfinite(p[3 * i]) && std::isfinite(p[3 * i + 1]) && std::isfinite(p[3 * i + 2])))
        mask[i] = 0;  // NaN is how numpy users mark a gap
      t.markers.set_valid(f, m, mask[i] != 0);
    }
  t.markers.labels = std::move(labels);
  t.markers.rate = rate;
  t.markers.first_frame = first_frame;
  t.markers.source_units = std::move(units);
  return t;
}

// A copy of `take` that shares its file (fills, corrupt: a new take of the same file).
Take derived(const Take& take, MarkerTake markers) {
  Take t;
  t.format = take.format;
  t.path = take.path;
  t.c3d = take.c3d;
  t.trc = take.trc;
  t.markers = std::move(markers);
  return t;
}


// The stem of the take's file, the name the CLI gives a subject calibrated from it.
std::string take_stem(const Take& t) { return t.path.empty() ? "take" : fs::path(t.path).stem().string(); }

py::tuple py_fill(const Take& take, const std::string& method_name, int max_gap, double max_gap_seconds,
               bool fill_edges, const std::vector<std::string>& donors) {
  // cmd_fill.cc's options, from the same arguments.
  const FillMethod method = parse_fill_method(method_name);
  FillOptions options;
  options.max_gap_frames = max_gap;
  if (max_gap < 0 || max_gap_seconds < 0) throw Error("fill: max_gap and max_gap_seconds are 0 or more");
  if (max_gap > 0 && max_gap_seconds > 0) throw Error("fill: give max_gap or max_gap_seconds, not both");
  if (max_gap_seconds > 0) {
    if (!(take.markers.rate > 0)) throw Error("fill: " + take.path + " has no frame rate; give max_gap in frames");
    options.max_gap_frames = std::max(1, static_cast<int>(std::lround(max_gap_seconds * take.markers.rate)));
  }
  options.fill_edges = fill_edges;
  for (const std::string& label : donors) {
    const int m = take.markers.find_marker(label);
    if (m < 0) throw Error("fill: donor \"" + label + "\" is not a marker of " + take.path);
    options.donors.push_back(m);
  }
  MarkerTake markers = take.markers;
  FillReport report;
  {
    py::gil_scoped_release release;
    report = fill_gaps(markers, method, options);
  }
  py::list gaps;
  for (const FilledGap& g : report.gaps)
    gaps.append(py::dict(py::arg("marker") = take.markers.labels[static_cast<std::size_t>(g.marker)],
                         py::arg("first") = g.first, py::arg("last") = g.last, py::arg("filled") = g.filled,
                         py::arg("why_not") = g.why_not));
  py::dict d(py::arg("method") = std::string(fill_method_name(method)), py::arg("gaps") = gaps,
             py::arg("filled_samples") = report.filled_samples, py::arg("unfilled_samples") = report.unfilled_samples);
  return py::make_tuple(derived(take, std::move(markers)), d);
}

py::tuple py_calibrate(const Take& take, const std::string& template_name, bool automatic, const std::string& name) {
  // cmd_calibrate.cc's --template and --auto, on the take's markers.
  if (automatic == !template_name.empty()) throw Error("calibrate: give template='cmu41' (a built-in template) or auto=True");
  py::gil_scoped_release release;
  Subject subject;
  std::string text;
  if (automatic) {
    AutoSubjectOptions options;
    options.name = !name.empty() ? name : take_stem(take);
    const AutoSubject found = build_auto_subject(take.markers, options);
    subject = found.subject;
    subject.calibration_rms_m = found.report.marker_rms;  // the repair's bar for this subject
    text = found.report.to_text();
  } else {
    MarkerCalibrateOptions options;
    options.name = !name.empty() ? name : take_stem(take);
    const TemplateCalibration cal = calibrate_from_markers(take.markers, load_template(template_name), options);
    subject = cal.subject;
    subject.calibration_rms_m = cal.report.rms;
    text = cal.report.to_text();
  }
  py::gil_scoped_acquire gil;
  return py::make_tuple(subject, text);
}

// Channels, their names, the joints and each joint's global transform (frames x joints x 4 x 4) of a
// motion; `lab` places the skeleton in the lab (metres), or null for skeleton units.
py::dict motion_dict(const Skeleton& skeleton, const Motion& motion, const LabTransform* lab) {
  std::vector<RigidTransform> globals;
  {
    py::gil_scoped_release release;
    globals = forward_kinematics(skeleton, motion);
  }
  const int frames = motion.num_frames, channels = motion.num_channels, joints = skeleton.num_joints();
  py::array_t<double> ch({frames, channels});
  std::copy(motion.values.begin(), motion.values.end(), ch.mutable_data());
  py::array_t<double> g({frames, joints, 4, 4});
  double* out = g.mutable_data();
  for (std::size_t i = 0; i < globals.size(); ++i, out += 16) {
    const Eigen::Matrix3d rot = lab ? Eigen::Matrix3d(lab->rotation * globals[i].rotation) : globals[i].rotation;
    const Eigen::Vector3d t = lab ? lab->to_lab(globals[i].translation) : globals[i].translation;
    for (int a = 0; a < 3; ++a) {
      for (int b = 0; b < 3; ++b) out[4 * a + b] = rot(a, b);
      out[4 * a + 3] = t(a);
    }
    out[12] = out[13] = out[14] = 0.0;
    out[15] = 1.0;
  }
  std::vector<std::string> channel_names, joint_names;
  for (int j = 0; j < joints; ++j) {
    const Joint& joint = skeleton.joint(j);
    joint_names.push_back(joint.name);
    for (Dof d : joint.channels) channel_names.push_back(joint.name + "." + dof_name(d));
  }
  return py::dict(py::arg("channels") = ch, py::arg("channel_names") = channel_names, py::arg("joints") = joint_names,
                  py::arg("globals") = g, py::arg("frame_time") = motion.frame_time);
}

// The Motion of a dict's "channels" (frames x the skeleton's channels) and "frame_time".
Motion motion_of(const py::dict& d, const Skeleton& skeleton) {
  auto ch = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(d["channels"]);
  if (!ch || ch.ndim() != 2 || ch.shape(1) != skeleton.num_channels())
    throw Error(fmt::format("write_bvh: channels must be frames x {} (the skeleton's channels)", skeleton.num_channels()));
  Motion m(static_cast<int>(ch.shape(0)), skeleton.num_channels(), d["frame_time"].cast<double>());
  std::copy(ch.data(), ch.data() + ch.size(), m.values.begin());
  return m;
}

py::dict py_read_motion(const fs::path& path, const py::object& skeleton) {
  Diagnostics diag;
  SkeletonMotion sm;
  {
    const std::string skeleton_path = path_text(skeleton);
    py::gil_scoped_release release;
    sm = read_skeleton_motion(path, skeleton_path, 0.0, &diag);
  }
  for (const Warning& w : diag.warnings)
    if (PyErr_WarnEx(PyExc_UserWarning, (path.string() + ": " + where_text(w)).c_str(), 1) < 0)
      throw py::error_already_set();
  py::dict d = motion_dict(sm.skeleton, sm.motion, nullptr);
  d["skeleton"] = py::cast(sm.skeleton);
  return d;
}

py::dict py_solve(const Take& take, const py::object& subject, const std::string& template_name, bool auto_subject,
               bool allow_missing, int threads, const py::object& progress) {
  // As `kinrepair solve`: template names the bare template; no subject at all: the one the repair chooses.
  Subject s;
  if (!template_name.empty()) {
    if (!subject.is_none() || auto_subject) throw Error("solve: give one of subject, template and auto_subject");
    s = load_template(template_name);
  } else {
    s = subject_choice(take, subject, "", auto_subject, threads).subject;
  }
  SolveOptions options;
  options.num_threads = threads;
  options.allow_missing_markers = allow_missing;
  PyProgress hook{progress};
  options.progress = hook.callback();
  SolveResult r;
  {
    py::gil_scoped_release release;
    r = solve_take(s, take.markers, options);
  }
  hook.rethrow();
  py::dict d = motion_dict(s.skeleton, r.motion, &s.lab);
  py::array_t<double> rms(static_cast<py::ssize_t>(r.rms.size()));
  std::copy(r.rms.begin(), r.rms.end(), rms.mutable_data());
  d["rms"] = rms;
  d["marker_rms"] = r.summary.marker_rms;
  d["summary"] = r.summary.to_string();
  d["subject"] = py::cast(s);
  d["skeleton"] = py::cast(s.skeleton);
  return d;
}

py::object truth_dict(const Truth& t) { return json_to_python(truth_file_text(t)); }

Take py_corrupt(const Take& clean, std::uint64_t seed, const std::string& profile_name, const py::object& patterns) {
  // As `kinrepair corrupt`: only the markers are broken; the file keeps everything else.
  const CorruptionProfile profile = CorruptionProfile::named(profile_name);
  const std::string pattern_dir = path_text(patterns);
  py::gil_scoped_release release;
  GapPatternLibrary library;
  if (!pattern_dir.empty()) {
    if (!fs::is_directory(pattern_dir)) throw Error("corrupt: patterns " + pattern_dir + " is not a folder");
    library = GapPatternLibrary::load_default(pattern_dir);
  }
  Corruption c = corrupt_take(clean.markers, profile, seed, library.empty() ? nullptr : &library);
  Truth truth = truth_of(c);
  Take t = derived(clean, std::move(c.take));
  t.truth = std::move(truth);
  return t;
}

py::object py_evaluate(const Take& clean, const Take& corrupted, const Take& repaired, const py::object& subject,
                    const std::string& method, int threads) {
  if (!corrupted.truth) throw Error("evaluate: the corrupted take carries no truth (make it with kinrepair.corrupt)");
  std::optional<Subject> s;
  if (!subject.is_none()) s = subject_choice(clean, subject, "", false, threads).subject;
  EvalReport report;
  {
    py::gil_scoped_release release;
    EvalOptions options;
    options.num_threads = threads;
    Corruption c;
    c.take = corrupted.markers;
    c.intervals = corrupted.truth->intervals;
    c.profile = corrupted.truth->profile;
    c.seed = corrupted.truth->seed;
    const CleanReference reference = make_clean_reference(clean.markers, s ? &*s : nullptr, options);
    MethodScore score;
    score.method = method;
    score_repair(reference, c, repaired.markers, options, score);
    report.rows.push_back(std::move(score));
    report.clean_solve_seconds = reference.seconds;
    report.rotations = s.has_value();
  }
  return json_to_python(dump_json(report_to_json(report)));
}

// `kinrepair eval`: cmd_eval.cc's steps, its subject rule (subject_for_command) and its JSON.
py::object py_eval_methods(const Take& clean, const py::object& subject, const std::string& template_name,
                           bool auto_subject, const std::string& methods_list, const std::vector<std::uint64_t>& seeds,
                           const std::string& profile_name, const py::object& patterns, int threads,
                           const py::object& progress) {
  if (seeds.empty()) throw Error("eval_methods: no seed");
  const CorruptionProfile profile = CorruptionProfile::named(profile_name);
  const std::vector<RepairMethodPtr> methods = make_methods(methods_list);
  Subject s;
  std::string how;
  if (!subject.is_none() && !py::isinstance<Subject>(subject)) {
    how = path_text(subject);
    s = read_subject(how);
  } else if (!template_name.empty()) {
    how = "template:" + template_name;
    s = load_template(template_name);
  } else {
    SubjectChoice c = subject_choice(clean, subject, "", auto_subject, threads);
    how = c.how;
    s = std::move(c.subject);
  }
  const std::string pattern_dir = path_text(patterns);
  PyProgress hook{progress};
  EvalReport report;
  std::vector<Corruption> corruptions;
  long samples = 0;
  bool have_patterns = false;
  {
    py::gil_scoped_release release;
    GapPatternLibrary library;
    if (!pattern_dir.empty()) {
      if (!fs::is_directory(pattern_dir)) throw Error("eval: --patterns " + pattern_dir + " is not a folder");
      library = GapPatternLibrary::load_default(pattern_dir);
    }
    have_patterns = !library.empty();
    for (std::uint64_t seed : seeds) {
      corruptions.push_back(corrupt_take(clean.markers, profile, seed, library.empty() ? nullptr : &library));
      for (const CorruptedInterval& iv : corruptions.back().intervals) samples += iv.length();
    }
    EvalOptions options;
    options.num_threads = threads;
    options.progress = hook.callback();
    report = evaluate(clean.markers, &s, corruptions, methods, options);
  }
  hook.rethrow();
  nlohmann::json out = report_to_json(report);
  out["take"] = clean.path;
  out["subject"] = how;
  out["profile"] = profile.name;
  out["seeds"] = seeds;
  out["frames"] = clean.markers.num_frames();
  out["markers"] = clean.markers.num_markers();
  out["rate"] = clean.markers.rate;
  out["corrupted_samples"] = samples;
  out["patterns"] = have_patterns;
  out["clean_solve_seconds"] = report.clean_solve_seconds;
  out["version"] = KINREPAIR_VERSION;
  return json_to_python(dump_json(out));
}

}  // namespace

PYBIND11_MODULE(kinrepair, m) {
  m.doc() = "kinrepair: repairs optical motion-capture marker data (docs/python.md).\n"
            "read/write C3D and TRC takes; repair, the marker-level fills, calibrate, solve, corrupt.";
  m.attr("__version__") = KINREPAIR_VERSION;

  g_error_type = PyErr_NewExceptionWithDoc(
      "kinrepair.Error",
      "An error of kinrepair: a file it cannot read or write, or a call it cannot do.\n"
      "str(e) is the whole line the CLI prints; e.file is the file (None when the error names none),\n"
      "e.place where in it ('byte 512', 'line 7', 'frame 12'; '' when nowhere in particular, None when\n"
      "not about a file), e.message what was wrong.",
      PyExc_Exception, nullptr);
  m.add_object("Error", py::handle(g_error_type));
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const FileError& e) {
      raise_error(e.what(), py::str(e.path()), py::str(e.where().to_string()), e.message());
    } catch (const Error& e) {
      raise_error(e.what(), py::none(), py::none(), e.what());
    }
  });

  py::class_<Subject>(m, "Subject", "A subject: a skeleton and its marker layout (a kinrepair-subject file).")
      .def_property_readonly("name", [](const Subject& s) { return s.name; })
      .def_property_readonly("markers", [](const Subject& s) {
        std::vector<std::string> v;
        for (const auto& mk : s.layout.markers) v.push_back(mk.label);
        return v;
      }, "The layout's marker labels.")
      .def_property_readonly("joints", [](const Subject& s) {
        std::vector<std::string> v;
        for (int j = 0; j < s.skeleton.num_joints(); ++j) v.push_back(s.skeleton.joint(j).name);
        return v;
      })
      .def_property_readonly("calibration_rms", [](const Subject& s) { return s.calibration_rms_m; },
                             "Marker RMS (m) of the calibration that made it (0: not recorded).")
      .def("save", [](const Subject& s, const fs::path& path) { write_subject(path, s); }, py::arg("path"),
           "Writes the subject file (JSON), as `kinrepair calibrate -o` does.")
      .def("__repr__", [](const Subject& s) {
        return fmt::format("<kinrepair.Subject {}: {} markers, {} joints>", s.name, s.layout.markers.size(),
                           s.skeleton.num_joints());
      });
  py::class_<Skeleton>(m, "Skeleton", "A skeleton: joints, their channels and rest offsets (skeleton units).")
      .def_property_readonly("joints", [](const Skeleton& k) {
        std::vector<std::string> v;
        for (int j = 0; j < k.num_joints(); ++j) v.push_back(k.joint(j).name);
        return v;
      })
      .def_property_readonly("num_channels", &Skeleton::num_channels)
      .def_property_readonly("metres_per_unit", &Skeleton::metres_per_unit);
  m.def("read_subject", [](const fs::path& path) { return read_subject(path); }, py::arg("path"),
        "Reads a subject file (kinrepair calibrate -o). Raises kinrepair.Error for a damaged one.");

  py::class_<Take>(m, "Take", R"(A marker take: the markers of a C3D or TRC file, in metres.

positions  numpy float64, frames x markers x 3, a view of the take's own storage (writeable)
valid      numpy bool, frames x markers, the same (False: missing; the position there means nothing)
labels, rate, first_frame, units, format ('c3d', 'trc' or '' when made here), path
parameters (C3D) every group and parameter as a dict; header (TRC) the header's keys
Only the markers are here (model outputs, unlabelled and never-valid points stay in the file and are
written back as read by kinrepair.write). Take(positions, valid=None, labels=None, rate=0.0,
first_frame=1, units='mm') makes one from arrays (NaN positions count as missing).)")
      .def(py::init(&make_take), py::arg("positions"), py::arg("valid") = py::none(),
           py::arg("labels") = std::vector<std::string>{}, py::arg("rate") = 0.0, py::arg("first_frame") = 1,
           py::arg("units") = "mm")
      .def_property_readonly("positions", &take_positions)
      .def_property_readonly("valid", &take_valid)
      .def_property("labels", [](const Take& t) { return t.markers.labels; },
                    [](Take& t, std::vector<std::string> labels) {
                      if (static_cast<int>(labels.size()) != t.markers.num_markers())
                        throw Error("labels: one per marker");
                      t.markers.labels = std::move(labels);
                    })
      .def_property("rate", [](const Take& t) { return t.markers.rate; }, [](Take& t, double r) { t.markers.rate = r; },
                    "Frames per second.")
      .def_property("first_frame", [](const Take& t) { return t.markers.first_frame; },
                    [](Take& t, int f) { t.markers.first_frame = f; }, "The number of the first frame as the file counts.")
      .def_property_readonly("units", [](const Take& t) { return t.markers.source_units; },
                             "The file's length unit ('mm', 'cm', 'm'); positions are in metres whatever it is.")
      .def_property_readonly("num_frames", [](const Take& t) { return t.markers.num_frames(); })
      .def_property_readonly("num_markers", [](const Take& t) { return t.markers.num_markers(); })
      .def_readonly("format", &Take::format)
      .def_readonly("path", &Take::path)
      .def_property_readonly("warnings", [](const Take& t) {
        std::vector<std::string> v;
        for (const Warning& w : t.warnings) v.push_back(where_text(w));
        return v;
      }, "What the reader worked around (the CLI's warnings).")
      .def_property_readonly("truncated", [](const Take& t) {
        return std::any_of(t.warnings.begin(), t.warnings.end(), [](const Warning& w) { return w.kind == WarningKind::kTruncated; });
      })
      .def_property_readonly("parameters", [](const Take& t) -> py::object {
        if (!t.c3d) return py::none();
        return c3d_parameters(*t.c3d);
      }, "C3D: {group: {parameter: value}}, every one in file order; text as str (arrays: list of str),\n"
         "numbers as int/float (arrays: numpy, shape the file's dimensions reversed). None for TRC.")
      .def_property_readonly("header", [](const Take& t) -> py::object {
        if (!t.trc) return py::none();
        return trc_header(*t.trc);
      }, "TRC: the header's keys and values. None for C3D.")
      .def_property_readonly("events", [](const Take& t) {
        py::list l;
        if (t.c3d)
          for (const c3d::Event& e : t.c3d->events)
            l.append(py::dict(py::arg("label") = e.label, py::arg("context") = e.context,
                              py::arg("description") = e.description, py::arg("subject") = e.subject,
                              py::arg("time") = e.time));
        return l;
      }, "C3D events: dicts of label, context, description, subject, time (s).")
      .def_property_readonly("analog", [](py::object self) -> py::object {
        const Take& t = self.cast<const Take&>();
        if (!t.c3d || t.c3d->analog.channels == 0) return py::none();
        const c3d::AnalogData& a = t.c3d->analog;
        return view(py::dtype::of<double>(), {py::ssize_t(a.frames) * a.samples_per_frame, a.channels},
                    {py::ssize_t(a.channels * sizeof(double)), py::ssize_t(sizeof(double))},
                    const_cast<double*>(a.values.data()), self, false);
      }, "C3D analog samples (scaled), samples x channels, read-only; None without analog data.")
      .def_property_readonly("analog_labels", [](const Take& t) {
        return t.c3d ? t.c3d->analog_labels() : std::vector<std::string>{};
      })
      .def_property_readonly("analog_rate", [](const Take& t) { return t.c3d ? t.c3d->analog_rate : 0.0; })
      .def_property_readonly("truth", [](const Take& t) -> py::object {
        if (!t.truth) return py::none();
        return truth_dict(*t.truth);
      }, "kinrepair.corrupt's take: the truth.json of what it broke, as a dict; None otherwise.")
      .def("copy", [](const Take& t) { return t; }, "A copy (its own arrays; the file shared, it is never changed).")
      .def("__repr__", [](const Take& t) {
        return fmt::format("<kinrepair.Take {}{}{} frames x {} markers at {} Hz>", t.path, t.path.empty() ? "" : ": ",
                           t.markers.num_frames(), t.markers.num_markers(), t.markers.rate);
      });

  m.def("read", [](const fs::path& path) {
    Take t;
    {
      py::gil_scoped_release release;
      t = read_take(path.string());
    }
    for (const Warning& w : t.warnings)
      if (PyErr_WarnEx(PyExc_UserWarning, (path.string() + ": " + where_text(w)).c_str(), 1) < 0)
        throw py::error_already_set();  // warnings turned into errors
    return t;
  }, py::arg("path"),
        "read(path) -> Take: a C3D or TRC file's markers (every other point, parameter, analog sample and\n"
        "event kept for write). Warnings of the read are Python warnings (and Take.warnings). Raises\n"
        "kinrepair.Error with .file, .place and .message for a file it cannot read.");
  m.def("write", [](const Take& take, const fs::path& path) {
    py::gil_scoped_release release;
    const std::string bytes = serialize_take(take, path.string());
    std::vector<fs::path> inputs;
    if (!take.path.empty()) inputs.emplace_back(take.path);
    write_file_atomically(path, bytes, inputs);
  }, py::arg("take"), py::arg("path"),
        "write(take, path): .c3d or .trc by the name. A take read from a C3D is written as that file with\n"
        "only its markers changed (samples a repair wrote marked filled), as the CLI writes it; never over\n"
        "the file it was read from. Written to a temporary file and renamed into place.");

  m.def("repair", &py_repair, kRepairDoc, py::arg("take"), py::kw_only(), py::arg("subject") = py::none(),
        py::arg("template") = "", py::arg("auto_subject") = false, py::arg("blend") = "cubic",
        py::arg("joint_position_threshold") = RepairOptions{}.detect.joint_position_threshold_m,
        py::arg("joint_rotation_threshold") = RepairOptions{}.detect.joint_rotation_threshold_deg,
        py::arg("marker_threshold") = RepairOptions{}.detect.marker_distance_threshold_m,
        py::arg("padding") = RepairOptions{}.fill.padding_frames,
        py::arg("refill_passes") = RepairOptions{}.refill_passes, py::arg("reference") = "robust-solve",
        py::arg("gaps_only") = false, py::arg("no_evidence_rule") = false, py::arg("no_distance_constraint") = false,
        py::arg("markers") = std::vector<std::string>{}, py::arg("exclude") = std::vector<std::string>{},
        py::arg("max_gap") = py::none(), py::arg("allow_truncated") = false, py::arg("force_subject") = false,
        py::arg("max_invented") = py::none(), py::arg("min_confidence") = 0.0, py::arg("decisions") = py::none(),
        py::arg("threads") = 0, py::arg("output") = py::none(), py::arg("progress") = py::none(),
        py::arg("final_solve") = false);

  m.def("fill", &py_fill, py::arg("take"), py::arg("method"), py::kw_only(), py::arg("max_gap") = 0,
        py::arg("max_gap_seconds") = 0.0, py::arg("fill_edges") = false, py::arg("donors") = std::vector<std::string>{},
        "fill(take, method, *, max_gap=0, max_gap_seconds=0.0, fill_edges=False, donors=[]) -> (Take, dict)\n"
        "A marker-level gap fill, as `kinrepair fill --method METHOD` (docs/fill.md): method is one of\n"
        "'linear', 'spline', 'quintic', 'pattern', 'rigid', 'pca', 'polynomial'. Returns the filled take\n"
        "and {'method', 'gaps': [{'marker', 'first', 'last', 'filled', 'why_not'}], 'filled_samples',\n"
        "'unfilled_samples'}. max_gap: leave longer gaps (frames; or max_gap_seconds); donors: labels for\n"
        "pattern/rigid.");
  m.attr("FILL_METHODS") = [] {
    std::vector<std::string> v;
    for (FillMethod f : all_fill_methods()) v.emplace_back(fill_method_name(f));
    return v;
  }();
  m.def("calibrate", &py_calibrate, py::arg("take"), py::kw_only(), py::arg("template") = "", py::arg("auto") = false,
        py::arg("name") = "",
        "calibrate(take, *, template='', auto=False, name='') -> (Subject, str)\n"
        "A subject for this person from the markers alone, as `kinrepair calibrate --template NAME` or\n"
        "`--auto` (docs/calibration.md): the subject and the calibration's report text.");
  m.def("solve", &py_solve, py::arg("take"), py::kw_only(), py::arg("subject") = py::none(), py::arg("template") = "",
        py::arg("auto_subject") = false, py::arg("allow_missing") = false, py::arg("threads") = 0,
        py::arg("progress") = py::none(),
        "solve(take, *, subject=None, template='', auto_subject=False, allow_missing=False, threads=0,\n"
        "      progress=None) -> dict\n"
        "The per-frame kinematic solve, as `kinrepair solve` (subject: a file or a Subject; template: the\n"
        "bare built-in template; neither: the subject the repair would choose). Returns 'channels'\n"
        "(frames x channels: radians and skeleton units, BVH order, names in 'channel_names'), 'globals'\n"
        "(frames x joints x 4 x 4, each joint's transform in the lab, metres; names in 'joints'), 'rms'\n"
        "(per frame, m), 'marker_rms', 'summary' (the CLI's line), 'frame_time', 'subject' and 'skeleton'\n"
        "(write_bvh writes it as the CLI's BVH). The GIL is released.");
  m.def("read_motion", &py_read_motion, py::arg("path"), py::arg("skeleton") = py::none(),
        "read_motion(path, skeleton=None) -> dict\n"
        "A skeleton motion: a BVH, or an AMC with its ASF (skeleton=). The dict has solve()'s 'channels',\n"
        "'channel_names', 'joints', 'globals' (in skeleton units: a motion file has no lab), 'frame_time'\n"
        "and 'skeleton'.");
  m.def("write_bvh", [](const py::dict& motion, const fs::path& path) {
    const Skeleton skeleton = motion["skeleton"].cast<Skeleton>();
    const Motion m = motion_of(motion, skeleton);
    py::gil_scoped_release release;
    write_bvh(path, skeleton, m);
  }, py::arg("motion"), py::arg("path"),
        "write_bvh(motion, path): a solve() or read_motion() dict (its 'skeleton', 'channels' and\n"
        "'frame_time') as BVH, the file `kinrepair solve -o take.bvh` writes.");
  m.def("write_gltf", [](const py::dict& motion, const fs::path& path, const py::object& markers,
                         const py::object& metres_per_unit, const py::object& name) {
    const Skeleton skeleton = motion["skeleton"].cast<Skeleton>();
    const Motion m = motion_of(motion, skeleton);
    GltfWriteOptions options;
    options.name = name.is_none() ? path.stem().string() : name.cast<std::string>();
    if (motion.contains("subject")) {
      // A solve: placed in its lab (Z-up, metres), like `kinrepair solve --gltf`.
      options = gltf_options_in_lab(motion["subject"].cast<Subject>(), options.name);
    } else {
      // A motion file: its own Y-up space, in metres by the given, known or guessed unit (as `convert`).
      options.up_axis = 1;
      if (!metres_per_unit.is_none()) {
        options.placement.scale = metres_per_unit.cast<double>();
      } else if (skeleton.metres_per_unit() > 0.0) {
        options.placement.scale = skeleton.metres_per_unit();
      } else {
        const BvhUnitGuess guess = bvh_unit_guess(skeleton);
        options.placement.scale = guess.metres_per_unit;
        const std::string text = fmt::format("{}: the motion's unit is not known: taken as {}; give metres_per_unit=",
                                             path.string(), guess.name);
        if (PyErr_WarnEx(PyExc_UserWarning, text.c_str(), 1) < 0) throw py::error_already_set();
      }
    }
    const Take* take = markers.is_none() ? nullptr : markers.cast<const Take*>();
    py::gil_scoped_release release;
    write_glb(path, skeleton, m, options, take ? &take->markers : nullptr);
  }, py::arg("motion"), py::arg("path"), py::kw_only(), py::arg("markers") = py::none(),
        py::arg("metres_per_unit") = py::none(), py::arg("name") = py::none(),
        "write_gltf(motion, path, *, markers=None, metres_per_unit=None, name=None)\n"
        "A solve() or read_motion() dict as glTF binary (.glb; docs/skeleton.md): the skeleton as nodes\n"
        "with its animation and a skinned stick figure, in metres. A solve() is placed in its lab (Z-up\n"
        "turned Y-up), as `kinrepair solve --gltf`; markers= (a Take of the same frames) adds its markers.\n"
        "A read_motion() stays in its own Y-up space, its unit the ASF's, metres_per_unit=, or guessed\n"
        "from its size with a warning (a BVH), as `kinrepair convert take.bvh take.glb`. name: the scene's\n"
        "and animation's (default the file's stem; the CLI uses the input's).");
  m.def("corrupt", &py_corrupt, py::arg("take"), py::kw_only(), py::arg("seed") = 1, py::arg("profile") = "default",
        py::arg("patterns") = py::none(),
        "corrupt(take, *, seed=1, profile='default', patterns=None) -> Take\n"
        "Breaks a clean take the way real sessions break, as `kinrepair corrupt` (docs/accuracy.md):\n"
        "profiles 'default', 'gaps', 'swaps', 'holden', 'none'; patterns: the data folder for real gap\n"
        "patterns. The result's .truth is the truth.json as a dict (every corrupted interval).");
  m.def("eval_methods", &py_eval_methods, py::arg("clean"), py::kw_only(), py::arg("subject") = py::none(),
        py::arg("template") = "", py::arg("auto_subject") = false, py::arg("methods") = "all",
        py::arg("seeds") = std::vector<std::uint64_t>{1, 2, 3, 4, 5}, py::arg("profile") = "default",
        py::arg("patterns") = py::none(), py::arg("threads") = 0, py::arg("progress") = py::none(),
        "eval_methods(clean, *, subject=None, template='', auto_subject=False, methods='all',\n"
        "             seeds=[1, 2, 3, 4, 5], profile='default', patterns=None, threads=0, progress=None) -> dict\n"
        "`kinrepair eval`: corrupts the clean take once per seed, runs every method (a comma-separated list,\n"
        "or 'all') on the same corrupted takes and scores them (docs/accuracy.md). Returns the dict\n"
        "`eval --json` writes, without its total 'seconds'. template: the bare template, as the CLI's.\n"
        "progress(done, total) counts seed x method runs. The GIL is released.");
  m.def("evaluate", &py_evaluate, py::arg("clean"), py::arg("corrupted"), py::arg("repaired"), py::kw_only(),
        py::arg("subject") = py::none(), py::arg("method") = "python", py::arg("threads") = 0,
        "evaluate(clean, corrupted, repaired, *, subject=None, method='python', threads=0) -> dict\n"
        "Scores a repair of `corrupted` (made by kinrepair.corrupt from `clean`) against the clean take, as\n"
        "`kinrepair eval` scores its methods (docs/accuracy.md): the eval JSON with one row (dpos_cm, and\n"
        "drot_deg when a subject is given: a subject file or a kinrepair.Subject).");
}
