// The batch's library parts on synthetic input: manifests, shards, hashes, records, the summary.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <fstream>

#include <nlohmann/json.hpp>

#include "kinrepair/batch/hash.h"
#include "kinrepair/batch/manifest.h"
#include "kinrepair/batch/state.h"
#include "kinrepair/batch/summary.h"
#include "kinrepair/core/error.h"
#include "kinrepair/core/file_io.h"
#include "test_support.h"

namespace kinrepair {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using kinrepair::testing::TempDir;

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(BatchManifest, ReadsTextLinesWithSubjectsTemplatesAndComments) {
  const auto takes = parse_manifest("# session 1\n\na/walk.c3d cmu41\n/abs/run.trc  subj/s1.json\nb/jump.c3d auto\nc/idle.c3d\n",
                                    false, "/data", "m.txt");
  ASSERT_EQ(takes.size(), 4u);
  EXPECT_EQ(takes[0].path, fs::path("/data/a/walk.c3d"));
  EXPECT_EQ(takes[0].subject_kind, BatchSubjectKind::kTemplate);
  EXPECT_EQ(takes[0].subject, "cmu41");
  EXPECT_EQ(takes[0].name, "walk");
  EXPECT_EQ(takes[0].source, "m.txt:3");
  EXPECT_EQ(takes[1].path, fs::path("/abs/run.trc"));
  EXPECT_EQ(takes[1].subject_kind, BatchSubjectKind::kFile);
  EXPECT_EQ(takes[1].subject, "/data/subj/s1.json");
  EXPECT_EQ(takes[2].subject_kind, BatchSubjectKind::kAuto);
  EXPECT_EQ(takes[3].subject_kind, BatchSubjectKind::kDefault);
  EXPECT_EQ(takes[3].source, "m.txt:6");
}

TEST(BatchManifest, ReadsCsvWithQuotesAndNames) {
  const auto takes = parse_manifest("subject,take,name\n,\"my takes/a,1.c3d\",first\n\"cmu41\",b.c3d,\n", true, "d", "m.csv");
  ASSERT_EQ(takes.size(), 2u);
  EXPECT_EQ(takes[0].path, fs::path("d/my takes/a,1.c3d"));
  EXPECT_EQ(takes[0].name, "first");
  EXPECT_EQ(takes[0].subject_kind, BatchSubjectKind::kDefault);
  EXPECT_EQ(takes[1].name, "b");
  EXPECT_EQ(takes[1].subject, "cmu41");
}

TEST(BatchManifest, SaysTheLineOfWhatItCannotRead) {
  EXPECT_THAT(error_of([] { parse_manifest("a.c3d\nb.c3d nosuchtemplate\n", false, "", "m.txt"); }),
              HasSubstr("m.txt: line 2: \"nosuchtemplate\" is neither"));
  EXPECT_THAT(error_of([] { parse_manifest("a.c3d x.json extra\n", false, "", "m.txt"); }), HasSubstr("m.txt: line 1: more than"));
  EXPECT_THAT(error_of([] { parse_manifest("take\n\"a.c3d\n", true, "", "m.csv"); }),
              HasSubstr("m.csv: line 2: a quoted field has no closing quote"));
  EXPECT_THAT(error_of([] { parse_manifest("take,subject\na.c3d\n", true, "", "m.csv"); }),
              HasSubstr("m.csv: line 2: 1 fields, the header has 2"));
  EXPECT_THAT(error_of([] { parse_manifest("file\na.c3d\n", true, "", "m.csv"); }), HasSubstr("line 1: unknown column \"file\""));
  EXPECT_THAT(error_of([] { parse_manifest("x/a.c3d\ny/a.c3d\n", false, "", "m.txt"); }),
              HasSubstr("m.txt:2: take y/a.c3d has the output name \"a\" of x/a.c3d (m.txt:1)"));
  EXPECT_THAT(error_of([] { parse_manifest("take,name\na.c3d,../up\n", true, "", "m.csv"); }), HasSubstr("line 2"));
}

TEST(BatchManifest, FormatReadsBackToTheSameTakes) {
  const auto takes = parse_manifest("take,subject,name\n\"a b/x,y.c3d\",cmu41,n1\nc.trc,s.json,n2\nd.c3d,auto,\n", true,
                                    "/base", "m.csv");
  const auto back = parse_manifest(format_manifest(takes, "/elsewhere"), true, "/ignored", "shard.csv");
  ASSERT_EQ(back.size(), takes.size());
  for (std::size_t i = 0; i < takes.size(); ++i) {
    EXPECT_EQ(back[i].path, takes[i].path);
    EXPECT_EQ(back[i].subject_kind, takes[i].subject_kind);
    EXPECT_EQ(back[i].subject, takes[i].subject);
    EXPECT_EQ(back[i].name, takes[i].name);
  }
}

TEST(BatchManifest, FolderListsTakesBelowItByRelativeName) {
  TempDir dir;
  fs::create_directories(dir / "s1");
  for (const char* f : {"b.c3d", "s1/a.TRC", "notes.txt", "s1/c.c3d"}) std::ofstream(dir / f) << "x";
  const auto takes = read_batch_takes(dir.path());
  ASSERT_EQ(takes.size(), 3u);
  EXPECT_EQ(takes[0].name, "b");
  EXPECT_EQ(takes[1].name, "s1/a");
  EXPECT_EQ(takes[2].name, "s1/c");
  EXPECT_THAT(error_of([&] { read_batch_takes(dir / "none"); }), HasSubstr("no such file or folder"));
  fs::create_directories(dir / "empty");
  EXPECT_THAT(error_of([&] { read_batch_takes(dir / "empty"); }), HasSubstr("lists no take"));
}

TEST(BatchShards, BalanceFramesLongestFirst) {
  // Longest first into the lightest: 100 | 60 | 50, 40 -> third (90), 30 -> second (90), 20 -> second
  // (the first of the lightest, 110), 10 -> third (100). Each shard in listed order.
  const auto shards = plan_shards({10, 100, 20, 60, 30, 50, 40}, 3);
  ASSERT_EQ(shards.size(), 3u);
  EXPECT_EQ(shards[0], (std::vector<std::size_t>{1}));
  EXPECT_EQ(shards[1], (std::vector<std::size_t>{2, 3, 4}));
  EXPECT_EQ(shards[2], (std::vector<std::size_t>{0, 5, 6}));
  EXPECT_EQ(plan_shards({5, 5}, 8).size(), 2u);  // no empty shards
}

TEST(BatchHash, KnownValueAndFileEqualsBytes) {
  // XXH3-128 of the empty input: the value xxhash's own test vectors give (high 64 bits first).
  EXPECT_EQ(hash_bytes(""), "99aa06d3014798d86001c324468d497f");
  TempDir dir;
  const std::string bytes(3 << 20, 'k');  // over the read block
  { std::ofstream(dir / "f", std::ios::binary) << bytes; }
  EXPECT_EQ(hash_file(dir / "f"), hash_bytes(bytes));
  std::string changed = bytes;
  changed[2 << 20] = 'j';
  EXPECT_NE(hash_bytes(changed), hash_bytes(bytes));
  ContentHash a, b;
  a.add("ab");
  a.add("c");
  b.add("a");
  b.add("bc");
  EXPECT_NE(a.hex(), b.hex());
  EXPECT_THAT(error_of([&] { hash_file(dir / "missing"); }), HasSubstr("missing: cannot open"));
}

TEST(BatchState, RecordsRoundTripAndCheckTheirOutputs) {
  TempDir dir;
  write_file_atomically(dir / "walk.c3d", "c3d bytes");
  BatchRecord r;
  r.name = "walk";
  r.input = "in/walk.c3d";
  r.key = "k1";
  r.status = BatchStatus::kDone;
  r.outputs["walk.c3d"] = hash_bytes("c3d bytes");
  r.seconds = 1.5;
  write_batch_record(dir.path(), r);
  const auto back = read_batch_record(dir.path(), "walk");
  ASSERT_TRUE(back);
  EXPECT_EQ(back->key, "k1");
  EXPECT_EQ(back->outputs, r.outputs);
  EXPECT_EQ(back->seconds, 1.5);
  std::string why;
  EXPECT_TRUE(batch_outputs_complete(dir.path(), *back, "k1", &why)) << why;
  EXPECT_FALSE(batch_outputs_complete(dir.path(), *back, "k2", &why));
  EXPECT_THAT(why, HasSubstr("settings changed"));
  write_file_atomically(dir / "walk.c3d", "c3d bytez");
  EXPECT_FALSE(batch_outputs_complete(dir.path(), *back, "k1", &why));
  EXPECT_THAT(why, HasSubstr("changed since it was written"));
  fs::remove(dir / "walk.c3d");
  EXPECT_FALSE(batch_outputs_complete(dir.path(), *back, "k1", &why));
  EXPECT_THAT(why, HasSubstr("is missing"));
  // A damaged record is no record: the take is done again.
  { std::ofstream(batch_state_dir(dir.path()) / "walk.record.json") << "{\"format\": \"kinrepair-batch-rec"; }
  EXPECT_FALSE(read_batch_record(dir.path(), "walk"));
  EXPECT_FALSE(read_batch_record(dir.path(), "other"));
}

std::string report(long frames, long markers, long filled, double before, double after) {
  nlohmann::json j;
  j["format"] = "kinrepair-repair-report";
  j["frames"] = frames;
  j["markers"] = markers;
  j["summary"] = {{"intervals", 7},
                  {"intervals_by_reason", {{"missing", 3}, {"far-from-reference", 2}, {"joint-disagreement", 1}, {"relabelled", 1}}},
                  {"filled_samples", filled},
                  {"input_solve_rms_mm", before},
                  {"output_solve_rms_mm", after}};
  return j.dump();
}

TEST(BatchSummary, FiguresFromTheReportsWorstFirst) {
  std::vector<BatchSummaryRow> rows(4);
  rows[0].name = "a";
  rows[0].status = "done";
  read_report_figures(report(100, 10, 50, 12.5, 3.25), "a.json", rows[0]);  // 5 % filled
  rows[1].name = "b";
  rows[1].status = "done";
  read_report_figures(report(100, 10, 200, 20.0, 4.0), "b.json", rows[1]);  // 20 %
  rows[1].report = "b.html";
  rows[2].name = "c";
  rows[2].status = "failed";
  rows[2].error = "c.c3d: bad, \"really\"";
  rows[3].name = "d";
  rows[3].status = "pending";
  EXPECT_EQ(rows[0].missing, 3);
  EXPECT_EQ(rows[0].relabelled, 1);
  EXPECT_DOUBLE_EQ(filled_fraction(rows[1]), 0.2);
  const auto worst = worst_first(rows);
  EXPECT_EQ(worst[0]->name, "c");
  EXPECT_EQ(worst[1]->name, "b");
  EXPECT_EQ(worst[2]->name, "a");
  EXPECT_EQ(worst[3]->name, "d");

  const nlohmann::json j = nlohmann::json::parse(summary_json(rows));
  EXPECT_EQ(j["totals"]["done"], 2);
  EXPECT_EQ(j["totals"]["failed"], 1);
  EXPECT_EQ(j["totals"]["pending"], 1);
  EXPECT_EQ(j["totals"]["frames"], 200);
  EXPECT_EQ(j["takes"][0]["solve_rms_after_mm"], 3.25);
  EXPECT_EQ(j["takes"][0]["intervals_by_reason"]["far-from-reference"], 2);
  EXPECT_EQ(j["takes"][2]["error"], "c.c3d: bad, \"really\"");

  const std::string csv = summary_csv(rows);
  EXPECT_THAT(csv, HasSubstr("\na,,done,100,10,7,3,2,1,1,50,12.5,3.25,0,,\n"));
  EXPECT_THAT(csv, HasSubstr("\nc,,failed,,,,,,,,,,,,,\"c.c3d: bad, \"\"really\"\"\"\n"));

  const std::string html = summary_html(rows, "batch <x>");
  EXPECT_THAT(html, HasSubstr("<title>batch &lt;x&gt;</title>"));
  EXPECT_THAT(html, HasSubstr("<a href=\"b.html\">b</a>"));
  EXPECT_EQ(html.find("http"), std::string::npos);  // self-contained
  // The table lists the worst first: c, then b, then a.
  EXPECT_LT(html.find("data-v=\"c\""), html.find("data-v=\"b\""));
  EXPECT_LT(html.find("data-v=\"b\""), html.find("data-v=\"a\""));
  EXPECT_THAT(error_of([] {
                BatchSummaryRow r;
                read_report_figures("{\"format\": \"other\"}", "x.json", r);
              }),
              HasSubstr("x.json: not a kinrepair repair report"));
}

}  // namespace
}  // namespace kinrepair
