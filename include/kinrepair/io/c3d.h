// C3D reader and writer.
//
// Reads every C3D variant (Intel, DEC/VAX and SGI/MIPS processors; integer and float storage)
// into a C3dFile that keeps everything needed to write the file back: the 512-byte header,
// every group and parameter verbatim and in file order, point data in file units with residual
// and camera mask, raw analog values. Writing always produces Intel float C3D.
//
// Bad input throws kinrepair::FileError naming the file, the byte offset and what was
// expected; oddities that can be worked around (missing parameters, truncated data, header and
// parameters disagreeing, ...) go to a Diagnostics list. Allocations are bounded by the size of
// the input: no count in the file is trusted before it is checked against the bytes present.
// See docs/c3d.md for the rules and the behaviour on every sample file.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "kinrepair/core/error.h"
#include "kinrepair/core/marker_take.h"

namespace kinrepair::c3d {

// Byte order and float format of a file (parameter header byte 4).
enum class Processor : int { kIntel = 84, kDec = 85, kSgi = 86 };
// Point and analog samples stored as scaled int16 or as float32 (sign of POINT:SCALE).
enum class Storage { kInteger, kFloat };

// Parameter types as coded in the file.
enum class ParameterType : int { kChar = -1, kByte = 1, kInt16 = 2, kFloat = 4 };

// One parameter record. Data are kept as raw bytes in HOST byte order (floats as host IEEE
// float, also for DEC files), column-major as in the file: element (i0, i1, ...) is at
// i0 + d0 * (i1 + d1 * (...)).
struct Parameter {
  std::string name;
  std::string description;
  bool locked = false;  // name length was negative in the file
  int group_id = 0;     // id of the owning group (positive), as in the file
  ParameterType type = ParameterType::kInt16;
  std::vector<int> dimensions;     // 0..7 dimensions, each 0..255; none = a scalar
  std::vector<std::uint8_t> data;  // element_count() * element_size() bytes, host order

  // Bytes per element: 1 (char, byte), 2 (int16) or 4 (float).
  int element_size() const { return type == ParameterType::kChar ? 1 : static_cast<int>(type); }
  // Number of elements: product of the dimensions (1 for a scalar).
  std::size_t element_count() const;

  // Element i as a number: char and byte as signed 8-bit, int16 as signed 16-bit, float
  // truncated toward zero. Throws kinrepair::Error when i is out of range.
  int as_int(std::size_t i = 0) const;
  // Element i with an unsigned reading of 8/16-bit integers (counts such as POINT:USED that
  // may exceed 32767); floats truncated (negative floats give 0). Throws Error when out of range.
  std::uint32_t as_uint(std::size_t i = 0) const;
  // Element i as a double (floats exact, integers signed). Throws Error when out of range.
  double as_number(std::size_t i = 0) const;
  // Element i as a float (integers converted). Throws Error when out of range.
  float as_float(std::size_t i = 0) const { return static_cast<float>(as_number(i)); }
  // Number of strings of a char parameter: elements / dimensions[0] (1 for a scalar char).
  std::size_t string_count() const;
  // String i of a char array (first dimension = width), trailing spaces and NULs trimmed.
  // Throws Error when the parameter is not char or i is out of range.
  std::string as_string(std::size_t i = 0) const;
  // All strings of a char array (empty vector for other types).
  std::vector<std::string> strings() const;
  // Number of values of a numeric parameter (element_count()), 0 for char.
  std::size_t size() const { return type == ParameterType::kChar ? 0 : element_count(); }

  // Builders (locked false, empty description, group_id 0: add_parameter sets it).
  static Parameter ints(std::string name, const std::vector<int>& values, bool scalar = false);
  static Parameter floats(std::string name, const std::vector<float>& values, bool scalar = false);
  // Char array of width max(len), one column per string (a single string: dims [len]).
  static Parameter chars(std::string name, const std::vector<std::string>& values);
  static Parameter chars(std::string name, const std::string& value);
};

// One group record with its parameters in file order.
struct Group {
  std::string name;
  std::string description;
  bool locked = false;
  int id = 0;  // positive group id (the file stores -id)
  std::vector<Parameter> parameters;

  Parameter* find(std::string_view parameter_name);  // case-insensitive, or nullptr
  const Parameter* find(std::string_view parameter_name) const;
};

// Event from the header (words 150-234) or the EVENT group.
struct Event {
  std::string label;
  std::string context;  // EVENT:CONTEXTS ("Left", "Right", ...); empty for header events
  std::string description;
  std::string subject;
  double time = 0.0;         // seconds (EVENT:TIMES minutes * 60 + seconds)
  bool from_header = false;  // header event (label <= 4 characters)
  bool displayed = true;     // header display flag (0 = on)
};

// The 512-byte header block. `words` holds all 256 16-bit words converted to host order (so
// that reserved words round trip); the decoded fields are what the reader used. serialize()
// rewrites the decoded fields and keeps every other word.
struct Header {
  std::array<std::uint16_t, 256> words{};
  int parameter_block = 2;           // byte 1: first block of the parameter section (1-based)
  int point_count = 0;               // word 2
  int analog_per_frame = 0;          // word 3: analog channels x samples per frame
  int first_frame = 1;               // word 4 (1-based, unsigned, saturates at 65535)
  int last_frame = 0;                // word 5
  int max_gap = 0;                   // word 6: maximum interpolation gap
  float scale = -1.0f;               // words 7-8: POINT scale; negative = float storage
  int data_start = 0;                // word 9: first block of the data section
  int analog_samples_per_frame = 0;  // word 10
  float frame_rate = 0.0f;           // words 11-12
  bool events_key = false;           // word 150 == 12345 (4-character event labels)
  std::vector<Event> events;         // header events (at most 18)
};

// Point data, frame-major: sample (f, p) is at f * points + p.
struct PointData {
  int frames = 0;
  int points = 0;
  std::vector<float> xyz;             // 3 per sample, FILE units (integer files: int16 x scale)
  std::vector<float> residual;        // file units (low byte of word 4 x |scale|); -1 = missing
  std::vector<std::uint8_t> cameras;  // camera mask (high byte of word 4)
  // Word 4 as stored (float files: the float; integer files: the int16), one per sample, or empty
  // (resize() empties it). serialize() writes it back for every sample whose residual and camera
  // mask it still decodes to, so that points nobody changed keep their bytes (word 4 values such
  // as -32748 or 3.61 that the encoding below would not reproduce).
  std::vector<float> word4;

  std::size_t index(int f, int p) const { return static_cast<std::size_t>(f) * points + p; }
  // The "valid" bit of the file: word 4 non-negative (residual >= 0).
  bool valid(int f, int p) const { return residual[index(f, p)] >= 0.0f; }
  const float* position(int f, int p) const { return &xyz[3 * index(f, p)]; }
  float* position(int f, int p) { return &xyz[3 * index(f, p)]; }
  void resize(int num_frames, int num_points);
};

// Analog data: sample s (0..samples_per_frame-1) of channel c in point frame f is at
// (f * samples_per_frame + s) * channels + c.
struct AnalogData {
  int frames = 0;
  int samples_per_frame = 0;
  int channels = 0;
  // The number stored in the file (int16 read signed or unsigned per ANALOG:FORMAT, or the
  // float of float files). Exact in float; serialize() writes these.
  std::vector<float> raw;
  // Per-channel factors used: value = (raw - offset[c]) * scale[c] * gen_scale.
  std::vector<double> offset;
  std::vector<double> scale;
  double gen_scale = 1.0;
  // Scaled values (same layout as raw), computed by the reader from raw.
  std::vector<double> values;

  std::size_t index(int f, int s, int c) const {
    return (static_cast<std::size_t>(f) * samples_per_frame + s) * channels + c;
  }
  double value(int f, int s, int c) const { return values[index(f, s, c)]; }
};

// A whole C3D file.
struct C3dFile {
  Header header;
  Processor processor = Processor::kIntel;  // as read
  Storage storage = Storage::kFloat;        // as read
  std::vector<Group> groups;                // file order, unknown ones included
  PointData points;
  AnalogData analog;
  std::vector<Event> events;  // header events, then EVENT group events
  // Values the reader settled on (see docs/c3d.md for the precedence rules).
  int first_frame = 1;             // number of frame 0 as the file counts (1-based)
  double point_rate = 0.0;         // Hz
  double analog_rate = 0.0;        // Hz = point_rate * analog.samples_per_frame
  float point_scale = -1.0f;       // POINT:SCALE (or header); |scale| scales residuals
  std::string point_units = "mm";  // POINT:UNITS

  Group* find_group(std::string_view name);  // case-insensitive, or nullptr
  const Group* find_group(std::string_view name) const;
  // GROUP:NAME parameter, or nullptr.
  Parameter* find(std::string_view group, std::string_view name);
  const Parameter* find(std::string_view group, std::string_view name) const;
  // Adds or replaces GROUP:NAME (creating the group with the next free id when missing) and
  // returns the stored parameter.
  Parameter& set_parameter(std::string_view group, Parameter parameter);

  // POINT:LABELS + LABELS2 + ... (one list, padded with "" or cut to the point count).
  std::vector<std::string> point_labels() const;
  std::vector<std::string> point_descriptions() const;
  // ANALOG:LABELS + LABELS2 + ... (padded/cut to the channel count).
  std::vector<std::string> analog_labels() const;
  int analog_channels() const { return analog.channels; }
};

// Parses a whole C3D file held in memory. `name_for_messages` names the file in errors.
// Throws FileError (file, byte offset, what was expected) for input that cannot be read:
// empty or short file, no 0x50 signature, unknown processor, data section before the
// parameters, counts that the file size cannot hold. Warnings go to `diag` when non-null.
C3dFile parse(std::string_view bytes, const std::string& name_for_messages, Diagnostics* diag = nullptr);
// Reads and parses a file (FileError also when it cannot be opened).
C3dFile read(const std::filesystem::path& path, Diagnostics* diag = nullptr);

// Serializes as Intel float C3D: header (decoded fields refreshed, other words kept, label
// range words 148-149 cleared), groups and parameters in their order (POINT:USED, FRAMES,
// SCALE, DATA_START, RATE and ANALOG:USED refreshed or added to match the data), points as
// float with word 4 = the stored PointData::word4 where it still decodes to the sample's residual
// and camera mask, else camera mask * 256 + round(residual / |scale|) or -1.0 when missing, analog
// raw values as float. Throws kinrepair::Error when the data arrays do not match their sizes.
std::string serialize(const C3dFile& file);
// serialize() then write_file_atomically (refuses to overwrite any of `inputs`).
void write(const std::filesystem::path& path, const C3dFile& file,
           const std::vector<std::filesystem::path>& inputs = {});

// How to treat samples whose three coordinates are exactly 0 with a non-negative residual.
enum class ZeroGaps {
  kAuto,     // missing when the file contains any such sample (a file that codes gaps as zeros)
  kMissing,  // always missing
  kValid,    // never: only residual < 0 marks a gap
};
struct TakeOptions {
  ZeroGaps zero_gaps = ZeroGaps::kAuto;
  // to_marker_take gives the markers only (classify_points in io/point_roles.h: no model outputs,
  // unlabelled or never-valid points), with MarkerTake::source_points naming each column's point.
  bool markers_only = false;
};

// Number of samples with residual >= 0 and X = Y = Z = 0 exactly (zero-coded gaps).
std::size_t count_zero_samples(const C3dFile& file);

// The markers of a file in metres: labels (LABELS + LABELS2..., "P<n>" for unnamed points),
// validity (residual < 0 or, per options, zero-coded), first frame, point rate, source units
// and gap_rule naming the rule used. Units other than mm/cm/m/dm/in/ft: warning, mm assumed.
MarkerTake to_marker_take(const C3dFile& file, const TakeOptions& options = {}, Diagnostics* diag = nullptr);

// Puts the positions of `take` back into `file`, converting metres to file units. The take holds
// every point of the file in order (empty source_points) or some of them (source_points, e.g. from
// TakeOptions::markers_only): then only those points change and every other point keeps its
// coordinates, residual, camera mask and stored word 4 exactly as read (for an Intel float input,
// its bytes in the written file are those of the input).
// Frames and labels must agree with the file (Error otherwise). Samples valid in the take and missing in
// the file (by the same rule as to_marker_take) are marked as filled: residual 0 (the spec's
// "interpolated") and camera mask 0. Samples valid in both keep their residual and mask (and their
// coordinates when the take's position is the file's); those valid in the file and invalid in the
// take become missing (residual -1, coordinates 0). Samples missing in both are not touched:
// coordinates, residual word and camera mask stay as read (their bytes in the written file are
// the input's for an Intel float input). Analog data, parameters and
// events are untouched. After this the file writes as float storage. `filled` (optional, frame-major,
// one per sample of the take) marks further samples as filled although the file had them (e.g. a
// repaired swap).
void replace_points(C3dFile& file, const MarkerTake& take, const TakeOptions& options = {},
                    const std::vector<std::uint8_t>* filled = nullptr);

// A new minimal valid C3D for a take: POINT group (USED, SCALE, RATE, DATA_START, FRAMES,
// LABELS[2..], DESCRIPTIONS, UNITS; LONG_FRAMES and TRIAL ACTUAL_START/END_FIELD beyond 65535
// frames), ANALOG:USED 0. Units: the take's source_units when known, else mm. Valid samples get
// residual 0, invalid ones -1.
C3dFile from_marker_take(const MarkerTake& take);

}  // namespace kinrepair::c3d
