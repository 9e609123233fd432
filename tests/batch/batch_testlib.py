"""Helpers of the batch's CLI and Slurm tests (standard library only)."""
import csv
import json
import os
import re
import subprocess
import sys

EXTENSIONS = (".c3d", ".bvh", ".json", ".html")

# The repair's timings: the only fields of a take's report that differ between two runs of the same
# repair. Everything else of the outputs is compared byte for byte.
TIMING_KEYS = ("seconds", "frames_per_second")


def fail(message):
    print("FAIL: " + message, file=sys.stderr)
    sys.exit(1)


def check(condition, message):
    if not condition:
        fail(message)


def run(cmd, expect=None, **kw):
    """Runs cmd (a list); expect: the exit code it must end with (None: any)."""
    p = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kw)
    if expect is not None and p.returncode != expect:
        fail("{} exited {} (expected {})\nstdout:\n{}\nstderr:\n{}".format(
            " ".join(cmd), p.returncode, expect, p.stdout, p.stderr))
    return p


def without_timings(report):
    """A take's report JSON without its timings."""
    summary = report.get("summary", {})
    for k in TIMING_KEYS:
        summary.pop(k, None)
    return report


def html_without_timings(text):
    """The HTML report with the embedded report's timing objects blanked (it embeds the JSON)."""
    text = re.sub(r'(\\?"seconds\\?"\s*:\s*)\{[^{}]*\}', r"\1{}", text)
    return re.sub(r'(\\?"frames_per_second\\?"\s*:\s*)[-+0-9.eE]+', r"\g<1>0", text)


def read(path, mode="rb"):
    with open(path, mode) as f:
        return f.read()


def compare_take_outputs(a_dir, b_dir, names):
    """Every output of each take in b_dir equals a_dir's: .c3d and .bvh byte for byte, .json and .html
    byte for byte but for the repair's timings."""
    for name in names:
        for ext in EXTENSIONS:
            a, b = os.path.join(a_dir, name + ext), os.path.join(b_dir, name + ext)
            check(os.path.isfile(a), a + " is missing")
            check(os.path.isfile(b), b + " is missing")
            if ext in (".c3d", ".bvh"):
                check(read(a) == read(b), "{} differs from {}".format(b, a))
            elif ext == ".json":
                ja, jb = without_timings(json.loads(read(a))), without_timings(json.loads(read(b)))
                check(ja == jb, "{} differs from {} (beyond the timings)".format(b, a))
                # The same bytes once the timings are blanked, too (key order, number text).
                ta = re.sub(r'"seconds": \{[^{}]*\}|"frames_per_second": [-+0-9.eE]+', "", read(a, "r"))
                tb = re.sub(r'"seconds": \{[^{}]*\}|"frames_per_second": [-+0-9.eE]+', "", read(b, "r"))
                check(ta == tb, "{} differs from {} as text (beyond the timings)".format(b, a))
            else:
                check(html_without_timings(read(a, "r")) == html_without_timings(read(b, "r")),
                      "{} differs from {} (beyond the timings)".format(b, a))


def no_partial_files(out_dir):
    """Nothing half written: no temporary file of an output set, no child output left over."""
    for root, _, files in os.walk(out_dir):
        for f in files:
            check(".kinrepair-tmp" not in f and not re.match(r"^\..*\.tmp", f),
                  "temporary file left: " + os.path.join(root, f))


def check_summary(out_dir, names, statuses=None):
    """summary.json, summary.csv and index.html agree with each take's own report JSON."""
    summary = json.loads(read(os.path.join(out_dir, "summary.json")))
    rows = {t["name"]: t for t in summary["takes"]}
    with open(os.path.join(out_dir, "summary.csv"), newline="") as f:
        csv_rows = {r["name"]: r for r in csv.DictReader(f)}
    html = read(os.path.join(out_dir, "index.html"), "r")
    check(sorted(rows) == sorted(names), "summary.json lists {} not {}".format(sorted(rows), sorted(names)))
    check(sorted(csv_rows) == sorted(names), "summary.csv lists {} not {}".format(sorted(csv_rows), sorted(names)))
    frames = 0
    for name in names:
        t, c = rows[name], csv_rows[name]
        want = (statuses or {}).get(name, "done")
        check(t["status"] == want, "{}: status {} not {}".format(name, t["status"], want))
        check(c["status"] == want, "{}: csv status {} not {}".format(name, c["status"], want))
        if want != "done":
            continue
        report = json.loads(read(os.path.join(out_dir, name + ".json")))
        s = report["summary"]
        frames += report["frames"]
        expect = {
            "frames": report["frames"],
            "intervals": s["intervals"],
            "samples_filled": s["filled_samples"],
            "solve_rms_before_mm": s["input_solve_rms_mm"],
            "solve_rms_after_mm": s["output_solve_rms_mm"],
        }
        for k, v in expect.items():
            check(t[k] == v, "{}: summary.json {} = {}, its report says {}".format(name, k, t[k], v))
            check(float(c[k]) == float(v), "{}: summary.csv {} = {}, its report says {}".format(name, k, c[k], v))
        for reason, col in (("missing", "missing"), ("far-from-reference", "far_from_reference"),
                            ("joint-disagreement", "joint_disagreement")):
            v = s["intervals_by_reason"][reason]
            check(t["intervals_by_reason"][reason] == v, "{}: {} intervals {} not {}".format(
                name, reason, t["intervals_by_reason"][reason], v))
            check(int(c[col]) == v, "{}: csv {} {} not {}".format(name, col, c[col], v))
        check(t["seconds"] > 0, name + ": no seconds")
        check('href="{}.html"'.format(name) in html, "index.html does not link {}.html".format(name))
    check(summary["totals"]["frames"] == frames, "total frames {} not {}".format(summary["totals"]["frames"], frames))
    return summary
