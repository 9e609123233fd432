// A batch's session summary (batch/summary.h).
#include "kinrepair/batch/summary.h"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "core/json_text.h"
#include "kinrepair/core/error.h"

namespace kinrepair {
namespace {

std::string html_escape(const std::string& s) {
  std::string out;
  for (char c : s) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      case '\'': out += "&#39;"; break;
      default: out += c;
    }
  }
  return out;
}

// A relative link to a file of the output folder: each path segment percent-encoded where needed.
std::string url_path(const std::string& s) {
  std::string out;
  for (unsigned char c : s) {
    if (std::isalnum(c) || c == '/' || c == '.' || c == '-' || c == '_' || c == '~')
      out += static_cast<char>(c);
    else
      out += fmt::format("%{:02X}", c);
  }
  return out;
}

std::string csv_field(const std::string& s) {
  if (s.find_first_of(",\"\n\r") == std::string::npos) return s;
  std::string out = "\"";
  for (char c : s) out += c == '"' ? std::string("\"\"") : std::string(1, c);
  return out + "\"";
}

// Shortest text that reads back to the same double (fmt's default), so a reader can check the
// summary's figures against the takes' reports exactly.
std::string number(double v) { return fmt::format("{}", v); }

long get_long(const nlohmann::json& j, const char* key) { return j.at(key).get<long>(); }

// The session's totals over its takes (the JSON's "totals", the page's first line).
struct SummaryTotals {
  long done = 0, failed = 0, pending = 0, frames = 0, filled = 0;
  double seconds = 0;
};

SummaryTotals summary_totals(const std::vector<BatchSummaryRow>& rows) {
  SummaryTotals t;
  for (const BatchSummaryRow& r : rows) {
    t.done += r.status == "done";
    t.failed += r.status == "failed";
    t.pending += r.status == "pending";
    t.frames += r.frames;
    t.filled += r.samples_filled;
    t.seconds += r.seconds;
  }
  return t;
}

}  // namespace

void read_report_figures(const std::string& json_text, const std::string& where, BatchSummaryRow& row) {
  const nlohmann::json j = parse_json_text(json_text, where);
  try {
    if (j.at("format") != "kinrepair-repair-report") throw Error("not a kinrepair repair report");
    row.frames = get_long(j, "frames");
    row.markers = get_long(j, "markers");
    const nlohmann::json& s = j.at("summary");
    row.intervals = get_long(s, "intervals");
    const nlohmann::json& by = s.at("intervals_by_reason");
    row.missing = get_long(by, "missing");
    row.far_from_reference = get_long(by, "far-from-reference");
    row.joint_disagreement = get_long(by, "joint-disagreement");
    row.relabelled = by.value("relabelled", 0L);
    row.samples_filled = get_long(s, "filled_samples");
    row.solve_rms_before_mm = s.at("input_solve_rms_mm").get<double>();
    if (s.contains("output_solve_rms_mm")) row.solve_rms_after_mm = s.at("output_solve_rms_mm").get<double>();
  } catch (const nlohmann::json::exception& e) {
    throw FileError(where, FileLocation(), std::string("not a kinrepair repair report: ") + e.what());
  } catch (const FileError&) {
    throw;
  } catch (const Error& e) {
    throw FileError(where, FileLocation(), e.what());
  }
}

double filled_fraction(const BatchSummaryRow& row) {
  const double samples = static_cast<double>(row.frames) * static_cast<double>(row.markers);
  return samples > 0 ? static_cast<double>(row.samples_filled) / samples : 0.0;
}

std::vector<const BatchSummaryRow*> worst_first(const std::vector<BatchSummaryRow>& rows) {
  std::vector<const BatchSummaryRow*> out;
  for (const BatchSummaryRow& r : rows) out.push_back(&r);
  auto rank = [](const BatchSummaryRow& r) { return r.status == "failed" ? 0 : r.status == "done" ? 1 : 2; };
  std::stable_sort(out.begin(), out.end(), [&](const BatchSummaryRow* a, const BatchSummaryRow* b) {
    if (rank(*a) != rank(*b)) return rank(*a) < rank(*b);
    const double fa = filled_fraction(*a), fb = filled_fraction(*b);
    if (fa != fb) return fa > fb;
    const double ra = a->solve_rms_after_mm.value_or(0), rb = b->solve_rms_after_mm.value_or(0);
    if (ra != rb) return ra > rb;
    return a->name < b->name;
  });
  return out;
}

std::string summary_json(const std::vector<BatchSummaryRow>& rows) {
  nlohmann::json j;
  j["format"] = "kinrepair-batch-summary";
  j["version"] = 1;
  nlohmann::json takes = nlohmann::json::array();
  for (const BatchSummaryRow& r : rows) {
    nlohmann::json t;
    t["name"] = r.name;
    t["input"] = r.input;
    t["status"] = r.status;
    if (!r.error.empty()) t["error"] = r.error;
    if (r.status == "done") {
      t["frames"] = r.frames;
      t["markers"] = r.markers;
      t["intervals"] = r.intervals;
      t["intervals_by_reason"] = {{"missing", r.missing},
                                  {"far-from-reference", r.far_from_reference},
                                  {"joint-disagreement", r.joint_disagreement},
                                  {"relabelled", r.relabelled}};
      t["samples_filled"] = r.samples_filled;
      t["solve_rms_before_mm"] = r.solve_rms_before_mm;
      if (r.solve_rms_after_mm) t["solve_rms_after_mm"] = *r.solve_rms_after_mm;
      t["seconds"] = r.seconds;
      if (!r.report.empty()) t["report"] = r.report;
    }
    takes.push_back(std::move(t));
  }
  const SummaryTotals tot = summary_totals(rows);
  j["totals"] = {{"takes", rows.size()}, {"done", tot.done},           {"failed", tot.failed},
                 {"pending", tot.pending}, {"frames", tot.frames},     {"samples_filled", tot.filled},
                 {"seconds", tot.seconds}};
  j["takes"] = std::move(takes);
  return dump_json(j, 2) + "\n";
}

std::string summary_csv(const std::vector<BatchSummaryRow>& rows) {
  std::string out =
      "name,input,status,frames,markers,intervals,missing,far_from_reference,joint_disagreement,relabelled,"
      "samples_filled,solve_rms_before_mm,solve_rms_after_mm,seconds,report,error\n";
  for (const BatchSummaryRow& r : rows) {
    const bool done = r.status == "done";
    auto n = [done](long v) { return done ? std::to_string(v) : std::string(); };
    out += fmt::format("{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}\n", csv_field(r.name), csv_field(r.input),
                       r.status, n(r.frames), n(r.markers), n(r.intervals), n(r.missing), n(r.far_from_reference),
                       n(r.joint_disagreement), n(r.relabelled), n(r.samples_filled),
                       done ? number(r.solve_rms_before_mm) : "",
                       done && r.solve_rms_after_mm ? number(*r.solve_rms_after_mm) : "",
                       done ? number(r.seconds) : "", csv_field(r.report), csv_field(r.error));
  }
  return out;
}

std::string summary_html(const std::vector<BatchSummaryRow>& rows, const std::string& title) {
  const SummaryTotals tot = summary_totals(rows);
  std::string h;
  h += "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>" + html_escape(title) + "</title>\n";
  h += "<style>body{font:14px system-ui,sans-serif;margin:1.5em;color:#222}table{border-collapse:collapse}"
       "th,td{padding:3px 8px;border-bottom:1px solid #ddd;text-align:right}th{cursor:pointer;background:#f4f4f4;"
       "user-select:none}td.t,th.t{text-align:left}tr.failed td{color:#b00}tr.pending td{color:#888}"
       "svg text{font:12px system-ui,sans-serif}</style></head><body>\n";
  h += "<h1>" + html_escape(title) + "</h1>\n";
  h += fmt::format("<p>{} takes: {} done, {} failed, {} pending; {} frames repaired in {:.1f} s of repair time.</p>\n",
                   rows.size(), tot.done, tot.failed, tot.pending, tot.frames, tot.seconds);

  // The worst takes first: the share of their samples the repair filled (failed takes in red).
  const std::vector<const BatchSummaryRow*> worst = worst_first(rows);
  std::vector<const BatchSummaryRow*> shown;
  for (const BatchSummaryRow* r : worst)
    if (r->status != "pending" && shown.size() < 25) shown.push_back(r);
  if (!shown.empty()) {
    double top = 0;
    for (const BatchSummaryRow* r : shown) top = std::max(top, filled_fraction(*r));
    if (top <= 0) top = 1;
    const int bar_w = 420, label_w = 240, row_h = 20;
    const int height = static_cast<int>(shown.size()) * row_h + 30;
    h += "<h2>Worst first: share of each take's samples filled</h2>\n";
    h += fmt::format("<svg width=\"{}\" height=\"{}\" role=\"img\" aria-label=\"worst takes\">\n",
                     label_w + bar_w + 160, height);
    for (std::size_t k = 0; k < shown.size(); ++k) {
      const BatchSummaryRow& r = *shown[k];
      const int y = static_cast<int>(k) * row_h + 4;
      const bool bad = r.status == "failed";
      const double w = bad ? bar_w : bar_w * filled_fraction(r) / top;
      std::string label = html_escape(r.name);
      if (!r.report.empty()) label = "<a href=\"" + html_escape(url_path(r.report)) + "\">" + label + "</a>";
      h += fmt::format("<text x=\"{}\" y=\"{}\" text-anchor=\"end\">{}</text>", label_w - 6, y + 14, label);
      h += fmt::format("<rect x=\"{}\" y=\"{}\" width=\"{:.1f}\" height=\"{}\" fill=\"{}\"/>", label_w, y,
                       std::max(w, 1.0), row_h - 6, bad ? "#c33" : "#4a7fb5");
      const std::string value =
          bad ? std::string("failed")
              : fmt::format("{:.2f} %{}", 100.0 * filled_fraction(r),
                            r.solve_rms_after_mm ? fmt::format(", RMS {:.1f} mm", *r.solve_rms_after_mm) : "");
      h += fmt::format("<text x=\"{:.1f}\" y=\"{}\">{}</text>\n", label_w + std::max(w, 1.0) + 6, y + 14, value);
    }
    h += "</svg>\n";
  }

  h += "<h2>Takes</h2>\n<p>Click a column to sort by it (again: the other way).</p>\n<table id=\"takes\"><thead><tr>";
  const char* heads[] = {"take", "status", "frames", "intervals", "missing", "far from reference",
                         "joint disagreement", "relabelled", "samples filled", "filled %", "solve RMS before (mm)",
                         "solve RMS after (mm)", "seconds", "error"};
  for (const char* c : heads) {
    const std::string s = c;
    const bool text = s == "take" || s == "status" || s == "error";
    h += fmt::format("<th class=\"{}\" data-type=\"{}\">{}</th>", text ? "t" : "", text ? "text" : "number", s);
  }
  h += "</tr></thead><tbody>\n";
  for (const BatchSummaryRow* rp : worst) {
    const BatchSummaryRow& r = *rp;
    const bool ok = r.status == "done";
    auto cell = [](const std::string& v, const std::string& sort) {
      return fmt::format("<td data-v=\"{}\">{}</td>", html_escape(sort), html_escape(v));
    };
    auto num = [&](long v) { return ok ? cell(std::to_string(v), std::to_string(v)) : std::string("<td data-v=\"\"></td>"); };
    auto real = [&](std::optional<double> v, int digits) {
      return ok && v ? cell(fmt::format("{:.{}f}", *v, digits), number(*v)) : std::string("<td data-v=\"\"></td>");
    };
    std::string name = html_escape(r.name);
    if (!r.report.empty()) name = "<a href=\"" + html_escape(url_path(r.report)) + "\">" + name + "</a>";
    h += fmt::format("<tr class=\"{}\"><td class=\"t\" data-v=\"{}\">{}</td>", html_escape(r.status), html_escape(r.name), name);
    h += "<td class=\"t\" data-v=\"" + r.status + "\">" + r.status + "</td>";
    h += num(r.frames) + num(r.intervals) + num(r.missing) + num(r.far_from_reference) + num(r.joint_disagreement) +
         num(r.relabelled) + num(r.samples_filled) + real(100.0 * filled_fraction(r), 2) +
         real(r.solve_rms_before_mm, 1) + real(r.solve_rms_after_mm, 1) + real(r.seconds, 2);
    h += "<td class=\"t\" data-v=\"" + html_escape(r.error) + "\">" + html_escape(r.error) + "</td></tr>\n";
  }
  h += "</tbody></table>\n";
  // Sorting: by each cell's data-v, as numbers for number columns (empty cells last).
  h += R"(<script>
(function () {
  var table = document.getElementById('takes');
  var heads = table.tHead.rows[0].cells;
  Array.prototype.forEach.call(heads, function (th, col) {
    th.addEventListener('click', function () {
      var up = th.getAttribute('data-dir') !== 'up';
      Array.prototype.forEach.call(heads, function (o) { o.removeAttribute('data-dir'); });
      th.setAttribute('data-dir', up ? 'up' : 'down');
      var number = th.getAttribute('data-type') === 'number';
      var body = table.tBodies[0];
      var rows = Array.prototype.slice.call(body.rows);
      rows.sort(function (a, b) {
        var x = a.cells[col].getAttribute('data-v'), y = b.cells[col].getAttribute('data-v');
        if (x === '' || y === '') return (x === '') - (y === '');
        var c = number ? parseFloat(x) - parseFloat(y) : x.localeCompare(y);
        return up ? c : -c;
      });
      rows.forEach(function (r) { body.appendChild(r); });
    });
  });
})();
</script>
</body></html>
)";
  return h;
}

}  // namespace kinrepair
