// A subject is checked on load (subject/subject.h, subject_limits): values beyond any body are
// refused with the file, the JSON pointer and the rule; numbers too large for a double too.
#include <gtest/gtest.h>

#include "kinrepair/calibrate/template.h"
#include "kinrepair/core/error.h"
#include "kinrepair/core/file_io.h"
#include "kinrepair/subject/subject.h"
#include "test_support.h"
#include "subject/subject_json.h"

namespace kinrepair {
namespace {

using nlohmann::json;

// The error of reading `j` (as written to a file) as a subject, "" when it reads.
std::string load_error(const testing::TempDir& dir, const std::string& text) {
  const auto path = dir / "subject.json";
  write_file_atomically(path, text);
  try {
    (void)read_subject(path);
  } catch (const FileError& e) {
    EXPECT_EQ(e.path(), path.string());
    return e.what();
  }
  return "";
}

struct Case {
  std::string pointer;  // what to change
  json value;
  std::string expect_pointer, expect_rule;
};

TEST(SubjectValidation, ValuesBeyondAnyBodyAreRefusedNamingFilePointerAndRule) {
  testing::TempDir dir;
  const json good = subject_to_json(load_template("cmu41"));
  ASSERT_EQ(load_error(dir, good.dump()), "");
  // Joint 1 is a bone (joint 0 the root); marker 0 has one attachment.
  const std::vector<Case> cases = {
      {"/skeleton/joints/1/offset/0", 1e308, "/skeleton/joints/1/offset", "must be <= 3 m for a bone"},
      {"/skeleton/joints/0/offset/2", 1e5, "/skeleton/joints/0/offset", "must be <= 1000 m"},
      {"/markers/0/attachments/0/offset/1", 1e20, "/markers/0/attachments/0/offset", "must be <= 3 m for a marker"},
      {"/lab/scale", 1e6, "/lab/scale", "must be between 1e-06 and 1000 (metres per skeleton unit)"},
      {"/lab/scale", 1e-9, "/lab/scale", "must be between"},
      {"/lab/translation/0", 5e3, "/lab/translation", "must be <= 1000 m"},
      {"/skeleton/metres_per_unit", 1e9, "/skeleton/metres_per_unit", "must be between 0 and 1000"},
      {"/skeleton/joints/2/limits/0/1", 1e10, "/skeleton/joints/2/limits/0/1", "rad must be within"},
      {"/calibration", json{{"marker_rms_m", 5.0}}, "/calibration/marker_rms_m", "must be between 0 and 1"},
      {"/calibration", json{{"marker_rms_m", -1.0}}, "/calibration/marker_rms_m", "must be between 0 and 1"},
      {"/calibration", 3, "/calibration", "expected an object"},
      {"/markers/0/attachments/0/weight", -0.5, "/markers/0/attachments/0/weight", "weight must be > 0"},
  };
  for (const Case& c : cases) {
    json j = good;
    j[json::json_pointer(c.pointer)] = c.value;
    const std::string msg = load_error(dir, j.dump());
    EXPECT_NE(msg.find((dir / "subject.json").string()), std::string::npos) << c.pointer << ": " << msg;
    EXPECT_NE(msg.find(c.expect_pointer + ":"), std::string::npos) << c.pointer << ": " << msg;
    EXPECT_NE(msg.find(c.expect_rule), std::string::npos) << c.pointer << ": " << msg;
  }
  // The bone bar is in metres: 3 m / lab.scale skeleton units is the largest bone that loads.
  const double scale = good["lab"]["scale"].get<double>();
  json j = good;
  j["skeleton"]["joints"][1]["offset"] = {2.9 / scale, 0.0, 0.0};
  EXPECT_EQ(load_error(dir, j.dump()), "");
  j["skeleton"]["joints"][1]["offset"] = {3.1 / scale, 0.0, 0.0};
  EXPECT_NE(load_error(dir, j.dump()).find("|offset| 3.1"), std::string::npos);
}

TEST(SubjectValidation, ANumberTooLargeForADoubleIsAFileError) {
  testing::TempDir dir;
  std::string text = subject_to_json(load_template("cmu41")).dump();
  const std::string scale = "\"scale\":";
  text.insert(text.find(scale) + scale.size(), "1e400,\"x\":");
  const std::string msg = load_error(dir, text);
  EXPECT_NE(msg.find("subject.json"), std::string::npos) << msg;
  EXPECT_NE(msg.find("number overflow"), std::string::npos) << msg;
  // Not UTF-8 is a syntax error with its byte offset.
  std::string latin = subject_to_json(load_template("cmu41")).dump();
  latin.replace(latin.find("LFHD"), 4, "LF\xC9");
  EXPECT_NE(load_error(dir, latin).find("subject.json: byte "), std::string::npos);
}

TEST(SubjectValidation, TheCalibrationResidualRoundTripsAndInMemorySubjectsAreCheckedToo) {
  testing::TempDir dir;
  Subject s = load_template("cmu41");
  EXPECT_EQ(s.calibration_rms_m, 0.0);  // not recorded in the shipped template
  s.calibration_rms_m = 0.0061;
  write_subject(dir / "s.json", s);
  EXPECT_EQ(read_subject(dir / "s.json").calibration_rms_m, 0.0061);
  s.lab.scale = 1e6;
  EXPECT_THROW(write_subject(dir / "bad.json", s), Error);
  EXPECT_FALSE(std::filesystem::exists(dir / "bad.json"));
  const auto p = find_subject_range_problem(s);
  ASSERT_TRUE(p.has_value());
  EXPECT_EQ(p->pointer, "/lab/scale");
}

}  // namespace
}  // namespace kinrepair
