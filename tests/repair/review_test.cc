// The review of a repair: intervals below min_confidence and those a person rejects are left as they
// were in the input, bit for bit; accepted ones are kept; decisions that match nothing are errors; the
// decisions file (repair/decisions.h).
#include <cmath>
#include <cstring>
#include <limits>

#include <gtest/gtest.h>

#include "kinrepair/calibrate/template.h"
#include "kinrepair/core/error.h"
#include "kinrepair/io/c3d.h"
#include "kinrepair/repair/decisions.h"
#include "kinrepair/repair/repair.h"
#include "repair/repair_state.h"
#include "test_support.h"

namespace kinrepair {
namespace {

// Three markers over 60 frames, B missing on 20-29; the "repair" moved every sample of its intervals.
struct Reviewed {
  MarkerTake input;
  RepairResult result;
};

RepairInterval interval(int marker, int first, int last, double confidence) {
  RepairInterval iv;
  iv.marker = marker;
  iv.first = first;
  iv.last = last;
  iv.confidence = confidence;
  return iv;
}

Reviewed reviewed() {
  Reviewed r;
  MarkerTake& t = r.input;
  t = MarkerTake(60, 3);
  t.labels = {"Sub:A", "Sub:B", "C"};
  for (int f = 0; f < 60; ++f)
    for (int m = 0; m < 3; ++m) t.set(f, m, Eigen::Vector3d(0.1 * f + m, std::sin(0.3 * f) / 3.0, 1.0 / (m + 3)));
  for (int f = 20; f < 30; ++f) {
    t.set_valid(f, 1, false);
    t.position(f, 1) = Eigen::Vector3d(std::numeric_limits<double>::quiet_NaN(), 7, 0);  // what a missing sample holds
  }
  r.result.repaired = t;
  r.result.intervals = {interval(0, 5, 9, 0.2), interval(0, 40, 44, 0.9), interval(1, 20, 29, 0.3),
                        interval(2, 10, 19, 1.0)};
  for (const RepairInterval& iv : r.result.intervals)
    for (int f = iv.first; f <= iv.last; ++f) r.result.repaired.set(f, iv.marker, Eigen::Vector3d(9, 9, f));
  return r;
}

// The bits of a sample (NaN included) and its validity are the input's.
void expect_as_input(const MarkerTake& out, const MarkerTake& in, int marker, int first, int last) {
  for (int f = first; f <= last; ++f) {
    EXPECT_EQ(out.valid(f, marker), in.valid(f, marker)) << "frame " << f;
    EXPECT_EQ(std::memcmp(out.position(f, marker).data(), in.position(f, marker).data(), 3 * sizeof(double)), 0)
        << "marker " << marker << " frame " << f;
  }
}

TEST(RepairReview, IntervalsBelowMinConfidenceAreLeftBitForBitAndAMissingOneStaysMissing) {
  Reviewed r = reviewed();
  RepairOptions o;
  o.min_confidence = 0.5;
  leave_reviewed_intervals(r.input, o, r.result);
  ASSERT_EQ(r.result.intervals.size(), 2u);
  EXPECT_EQ(r.result.intervals[0].first, 40);
  EXPECT_EQ(r.result.intervals[1].marker, 2);
  ASSERT_EQ(r.result.left_intervals.size(), 2u);
  for (const LeftInterval& left : r.result.left_intervals) EXPECT_EQ(left.why, LeftReason::kLowConfidence);
  expect_as_input(r.result.repaired, r.input, 0, 5, 9);
  expect_as_input(r.result.repaired, r.input, 1, 20, 29);
  EXPECT_FALSE(r.result.repaired.valid(25, 1));
  // The kept ones keep their fill.
  EXPECT_EQ(r.result.repaired.position(42, 0), Eigen::Vector3d(9, 9, 42));
  EXPECT_EQ(r.result.accepted_below_confidence, 0);
}

TEST(RepairReview, ARejectedIntervalIsLeftAndAnAcceptedOneKeptBelowMinConfidence) {
  Reviewed r = reviewed();
  RepairOptions o;
  o.min_confidence = 0.5;
  // By the label as in the take and without its subject prefix alike.
  o.decisions = {{"Sub:A", 5, 9, IntervalDecision::Kind::kAccept},
                 {"C", 10, 19, IntervalDecision::Kind::kReject},
                 {"B", 20, 29, IntervalDecision::Kind::kReject}};
  leave_reviewed_intervals(r.input, o, r.result);
  ASSERT_EQ(r.result.intervals.size(), 2u);
  EXPECT_EQ(r.result.intervals[0].first, 5);
  EXPECT_EQ(r.result.intervals[1].first, 40);
  EXPECT_EQ(r.result.accepted_below_confidence, 1);
  ASSERT_EQ(r.result.left_intervals.size(), 2u);
  EXPECT_EQ(r.result.left_intervals[0].interval.marker, 1);
  EXPECT_EQ(r.result.left_intervals[0].why, LeftReason::kRejected);  // rejected wins over low confidence
  EXPECT_EQ(r.result.left_intervals[1].interval.marker, 2);
  EXPECT_EQ(r.result.left_intervals[1].why, LeftReason::kRejected);
  expect_as_input(r.result.repaired, r.input, 2, 10, 19);
  expect_as_input(r.result.repaired, r.input, 1, 20, 29);
  EXPECT_EQ(r.result.repaired.position(7, 0), Eigen::Vector3d(9, 9, 7));
}

TEST(RepairReview, RejectingOneHalfOfARelabelledSwapLeavesTheOtherHalfToo) {
  // A and B swapped on frames 10-14 in the input; the repair gave each its own sample back (two relabelled
  // intervals). Rejecting A's half alone would leave B's sample under both labels.
  for (const char* rejected : {"A", "B"}) {
    Reviewed r = reviewed();
    r.result.repaired = r.input;
    r.result.intervals.clear();
    for (int m : {0, 1}) {
      RepairInterval iv = interval(m, 10, 14, 0.9);
      iv.reason = IntervalReason::kRelabelled;
      r.result.intervals.push_back(iv);
    }
    r.result.intervals.push_back(interval(2, 10, 19, 1.0));  // another marker's interval: kept
    for (int f = 10; f <= 14; ++f) {
      r.result.repaired.set(f, 0, r.input.position(f, 1));
      r.result.repaired.set(f, 1, r.input.position(f, 0));
    }
    RepairOptions o;
    o.decisions = {{rejected, 10, 14, IntervalDecision::Kind::kReject}, {"C", 10, 19, IntervalDecision::Kind::kAccept}};
    leave_reviewed_intervals(r.input, o, r.result);
    ASSERT_EQ(r.result.left_intervals.size(), 2u) << rejected;
    for (const LeftInterval& left : r.result.left_intervals) EXPECT_EQ(left.why, LeftReason::kRejected);
    ASSERT_EQ(r.result.intervals.size(), 1u);
    EXPECT_EQ(r.result.intervals[0].marker, 2);
    expect_as_input(r.result.repaired, r.input, 0, 10, 14);
    expect_as_input(r.result.repaired, r.input, 1, 10, 14);
    for (int f = 10; f <= 14; ++f) EXPECT_NE(r.result.repaired.position(f, 0), r.result.repaired.position(f, 1));
  }
}

TEST(RepairReview, ADecisionThatMatchesNoIntervalIsAnErrorNamingIt) {
  Reviewed r = reviewed();
  RepairOptions o;
  o.decisions = {{"C", 10, 18, IntervalDecision::Kind::kReject}};
  try {
    leave_reviewed_intervals(r.input, o, r.result);
    FAIL() << "no error";
  } catch (const Error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("\"C\" rejected frames 10-18"), std::string::npos) << what;
    EXPECT_NE(what.find("10-19"), std::string::npos) << what;  // what the repair has for C
    EXPECT_NE(what.find("another take"), std::string::npos) << what;
  }
  o.decisions = {{"NOSUCH", 10, 19, IntervalDecision::Kind::kReject}};
  EXPECT_THROW(leave_reviewed_intervals(r.input, o, r.result), Error);
  // Two decisions that disagree on one interval.
  o.decisions = {{"C", 10, 19, IntervalDecision::Kind::kReject}, {"C", 10, 19, IntervalDecision::Kind::kAccept}};
  EXPECT_THROW(leave_reviewed_intervals(r.input, o, r.result), Error);
}

TEST(RepairReview, OptionsAreValidated) {
  RepairOptions o;
  o.min_confidence = 1.5;
  EXPECT_THROW(o.validate(), Error);
  o.min_confidence = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(o.validate(), Error);
  o.min_confidence = 1.0;
  EXPECT_NO_THROW(o.validate());
  o.decisions = {{"A", 10, 9, IntervalDecision::Kind::kReject}};
  EXPECT_THROW(o.validate(), Error);
  o.decisions = {{"", 1, 2, IntervalDecision::Kind::kReject}};
  EXPECT_THROW(o.validate(), Error);
}

TEST(RepairDecisions, TheFileReadsBackWhatWasWritten) {
  DecisionsFile file;
  file.input = "takes/01_01.c3d";
  file.frames = 2751;
  file.markers = 41;
  file.decisions = {{"LKNE", 10, 40, IntervalDecision::Kind::kReject}, {"RFHD", 0, 3, IntervalDecision::Kind::kAccept}};
  const std::string text = format_decisions(file);
  EXPECT_NE(text.find("\"format\": \"kinrepair-decisions\""), std::string::npos) << text;
  const DecisionsFile back = parse_decisions(text, "d.json");
  EXPECT_EQ(back.input, file.input);
  EXPECT_EQ(back.frames, file.frames);
  EXPECT_EQ(back.markers, file.markers);
  ASSERT_EQ(back.decisions.size(), 2u);
  EXPECT_EQ(back.decisions[0].marker, "LKNE");
  EXPECT_EQ(back.decisions[0].first, 10);
  EXPECT_EQ(back.decisions[0].last, 40);
  EXPECT_EQ(back.decisions[0].decision, IntervalDecision::Kind::kReject);
  EXPECT_EQ(back.decisions[1].decision, IntervalDecision::Kind::kAccept);
  // frames and markers are optional.
  const DecisionsFile bare =
      parse_decisions(R"({"format": "kinrepair-decisions", "version": 1, "decisions": []})", "d.json");
  EXPECT_FALSE(bare.frames);
  EXPECT_TRUE(bare.decisions.empty());
  MarkerTake take(2751, 41);
  EXPECT_NO_THROW(check_decisions_fit(file, take, "d.json"));
  EXPECT_THROW(check_decisions_fit(file, MarkerTake(2750, 41), "d.json"), Error);
  EXPECT_THROW(check_decisions_fit(file, MarkerTake(2751, 40), "d.json"), Error);
}

// The message of parse_decisions on `text`.
std::string parse_error(const std::string& text) {
  try {
    parse_decisions(text, "review/d.json");
  } catch (const FileError& e) {
    EXPECT_EQ(e.path(), "review/d.json");
    return e.what();
  }
  ADD_FAILURE() << "no error for " << text;
  return "";
}

TEST(RepairDecisions, AMalformedFileSaysFilePlaceAndProblem) {
  const std::string head = R"({"format": "kinrepair-decisions", "version": 1, )";
  EXPECT_NE(parse_error(head + R"("decisions": [)").find("byte "), std::string::npos);
  EXPECT_NE(parse_error(R"({"format": "kinrepair-repair-report", "version": 1, "decisions": []})").find("/format"),
            std::string::npos);
  EXPECT_NE(parse_error(R"({"format": "kinrepair-decisions", "version": 2, "decisions": []})").find("/version"),
            std::string::npos);
  EXPECT_NE(parse_error(head + R"("decisions": {}})").find("/decisions: must be an array"), std::string::npos);
  EXPECT_NE(parse_error(head + R"("decisions": [{"marker": "A", "first": 1, "last": 2, "decision": "maybe"}]})")
                .find("/decisions/0/decision"),
            std::string::npos);
  EXPECT_NE(parse_error(head + R"("decisions": [{"marker": "A", "first": 1, "last": 2, "decison": "reject"}]})")
                .find("/decisions/0/decison: unknown key"),
            std::string::npos);
  EXPECT_NE(parse_error(head + R"("decisions": [{"marker": "A", "first": 5, "last": 2, "decision": "reject"}]})")
                .find("/decisions/0/last"),
            std::string::npos);
  EXPECT_NE(parse_error(head + R"("decisions": [{"marker": "A", "first": 1.5, "last": 2, "decision": "reject"}]})")
                .find("/decisions/0/first"),
            std::string::npos);
  EXPECT_NE(parse_error(head + R"("frames": -3, "decisions": []})").find("/frames"), std::string::npos);
  EXPECT_NE(parse_error(head + R"("decisions": [{"marker": "A", "first": 1, "last": 2, "decision": "reject"},
                                                {"marker": "A", "first": 1, "last": 2, "decision": "accept"}]})")
                .find("/decisions/1: decides \"A\" frames 1-2 otherwise than /decisions/0"),
            std::string::npos);
  EXPECT_THROW(read_decisions("/nonexistent/d.json"), Error);
}

// A whole real repair: CMU 01_01 (real gaps) with the cmu41 template.
TEST(RepairReviewSlow, RejectedIntervalsOfARealTakeAreTheInputAndTheRestIsThePlainRepair) {
  KINREPAIR_REQUIRE_DATA();
  const MarkerTake take = c3d::to_marker_take(c3d::read(testing::data_file("takes/cmu-01_01/01_01.c3d")));
  const Subject subject = load_template("cmu41");
  RepairOptions opt;
  opt.final_solve = false;
  opt.run.num_threads = 2;
  const RepairResult plain = repair_take(subject, take, opt);
  ASSERT_GE(plain.intervals.size(), 3u);
  // Reject the first interval, the longest one and the last (decisions by label as the report writes it).
  std::vector<std::size_t> picks = {0, plain.intervals.size() - 1};
  std::size_t longest = 0;
  for (std::size_t i = 0; i < plain.intervals.size(); ++i)
    if (plain.intervals[i].last - plain.intervals[i].first > plain.intervals[longest].last - plain.intervals[longest].first)
      longest = i;
  if (longest != 0 && longest + 1 != plain.intervals.size()) picks.push_back(longest);
  std::vector<std::uint8_t> rejected(static_cast<std::size_t>(take.num_frames()) * take.num_markers(), 0);
  for (std::size_t i : picks) {
    const RepairInterval& iv = plain.intervals[i];
    opt.decisions.push_back({take.labels[iv.marker], iv.first, iv.last, IntervalDecision::Kind::kReject});
    for (int f = iv.first; f <= iv.last; ++f) rejected[static_cast<std::size_t>(f) * take.num_markers() + iv.marker] = 1;
  }
  const RepairResult r = repair_take(subject, take, opt);
  EXPECT_EQ(r.intervals.size(), plain.intervals.size() - picks.size());
  ASSERT_EQ(r.left_intervals.size(), picks.size());
  for (const LeftInterval& left : r.left_intervals) EXPECT_EQ(left.why, LeftReason::kRejected);
  long differing = 0;
  for (int f = 0; f < take.num_frames(); ++f)
    for (int c = 0; c < take.num_markers(); ++c) {
      const std::size_t t = static_cast<std::size_t>(f) * take.num_markers() + c;
      const MarkerTake& expected = rejected[t] ? take : plain.repaired;
      ASSERT_EQ(r.repaired.valid(f, c), expected.valid(f, c)) << take.labels[c] << " frame " << f;
      ASSERT_EQ(std::memcmp(r.repaired.position(f, c).data(), expected.position(f, c).data(), 3 * sizeof(double)), 0)
          << take.labels[c] << " frame " << f;
      ASSERT_EQ(r.changed[t], rejected[t] ? 0 : plain.changed[t]);
      differing += rejected[t] && plain.changed[t];
    }
  EXPECT_GT(differing, 0);
  // The gaps rejected stay missing where the input had no sample.
  for (const LeftInterval& left : r.left_intervals)
    EXPECT_EQ(r.repaired.missing_frames(left.interval.marker) >= left.interval.frames_missing, true);
}

}  // namespace
}  // namespace kinrepair
