#!/usr/bin/env python3
"""CLI tests of `kinrepair batch` (docs/batch.md).

usage: batch_cli_test.py CASE KINREPAIR WORKDIR [DATA_DIR]

Fast cases (CliBatch.*) on small takes made by `kinrepair synth`; slow ones (CliBatchSlow.*) on the
real takes of DATA_DIR. Exit 0: passed, 1: failed, 77: skipped (says why).
"""
import json
import os
import shutil
import signal
import subprocess
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from batch_testlib import (check, check_summary, compare_take_outputs, fail, no_partial_files, read,  # noqa: E402
                           run)

CASE, CLI, WORK = sys.argv[1], sys.argv[2], sys.argv[3]
DATA = sys.argv[4] if len(sys.argv) > 4 else ""


def fresh(name):
    d = os.path.join(WORK, CASE, name)
    shutil.rmtree(d, ignore_errors=True)
    os.makedirs(d)
    return d


def synth_takes(folder, specs):
    """Small walker takes: (name, frames, seed)."""
    for name, frames, seed in specs:
        run([CLI, "-q", "synth", "-o", os.path.join(folder, name + ".c3d"), "--frames", str(frames), "--seed",
             str(seed)], expect=0)


def shared_subject():
    """A subject of the synthetic walker, calibrated once (the `setup` case, a CTest fixture) and given
    to the takes as --subject: a template's calibration per take would be most of each repair's time
    (0.7 s of 0.8 s on 120 frames, and ~30x that under the sanitizers)."""
    path = os.path.join(WORK, "subject.json")
    if not os.path.isfile(path):
        os.makedirs(WORK, exist_ok=True)
        take = os.path.join(WORK, "subject-take.c3d")
        run([CLI, "-q", "synth", "-o", take, "--frames", "120", "--seed", "1"], expect=0)
        run([CLI, "-q", "calibrate", "--markers", take, "--template", "cmu41", "-o", path + ".tmp"], expect=0)
        os.replace(path + ".tmp", path)
    return path


def case_setup():
    # Made anew each run: a subject of an earlier build is not this build's calibration.
    if os.path.exists(os.path.join(WORK, "subject.json")):
        os.remove(os.path.join(WORK, "subject.json"))
    shared_subject()


def batch(*args, expect=None):
    return run([CLI, "batch"] + list(args), expect=expect)


def mtimes(out, names):
    return {n: os.stat(os.path.join(out, n + ".c3d")).st_mtime_ns for n in names}


def case_resume_skip_fail_retry():
    """Failures recorded and kept apart; complete takes skipped; --retry-failed."""
    takes = fresh("takes")
    synth_takes(takes, [("walk1", 60, 1), ("walk2", 70, 2)])
    with open(os.path.join(takes, "broken.c3d"), "wb") as f:
        f.write(b"\x02\x50not a c3d file at all" * 10)
    out = os.path.join(WORK, CASE, "out")
    shutil.rmtree(out, ignore_errors=True)
    names = ["walk1", "walk2"]
    p = batch(takes, "--out-dir", out, "--subject", shared_subject(), expect=1)
    check("1 of 3 takes failed" in p.stderr, "no failure count: " + p.stderr)
    check("broken.c3d" in p.stderr, "the failed take is not named: " + p.stderr)
    summary = check_summary(out, names + ["broken"], {"broken": "failed"})
    broken = [t for t in summary["takes"] if t["name"] == "broken"][0]
    check("broken.c3d" in broken["error"], "the failure's error is not the repair's: " + broken["error"])
    check(not os.path.exists(os.path.join(out, "broken.c3d")), "a failed take has outputs")
    no_partial_files(out)

    # Again: nothing repaired (outputs untouched), the failure said and kept.
    before = mtimes(out, names)
    p = batch(takes, "--out-dir", out, "--subject", shared_subject(), expect=1)
    check("0 repaired, 2 up to date, 1 failed" in p.stderr, "rerun did not skip: " + p.stderr)
    check("failed in an earlier run, skipped (--retry-failed)" in p.stderr, p.stderr)
    check(mtimes(out, names) == before, "a complete take was written again")

    # --retry-failed runs the failed one again (and it fails again, still alone).
    p = batch(takes, "--out-dir", out, "--subject", shared_subject(), "--retry-failed", expect=1)
    check("0 repaired, 2 up to date, 1 failed" in p.stderr and "earlier run" not in p.stderr, p.stderr)


def case_redo_what_changed():
    """A damaged output, a changed input, other settings: those takes again, the others not. The
    output folder is inside the folder of takes: its repaired takes are never taken for takes."""
    takes = fresh("takes")
    synth_takes(takes, [("walk1", 60, 1), ("walk2", 70, 2)])
    out = os.path.join(takes, "repaired")
    names = ["walk1", "walk2"]
    batch(takes, "--out-dir", out, "--subject", shared_subject(), expect=0)
    before = mtimes(out, names)
    # A damaged output is repaired again; the other take is not (and "2 takes": not the outputs).
    with open(os.path.join(out, "walk2.bvh"), "ab") as f:
        f.write(b"x")
    p = batch(takes, "--out-dir", out, "--subject", shared_subject(), expect=0)
    check("batch: 2 takes: 1 repaired, 1 up to date, 0 failed" in p.stderr, "damaged output not redone: " + p.stderr)
    check(mtimes(out, ["walk1"]) == {"walk1": before["walk1"]}, "walk1 was written again")
    check_summary(out, names)
    # A changed input: that take again; other settings: every take again.
    synth_takes(takes, [("walk1", 60, 5)])
    p = batch(takes, "--out-dir", out, "--subject", shared_subject(), expect=0)
    check("batch: 2 takes: 1 repaired, 1 up to date" in p.stderr, "changed input did not rerun: " + p.stderr)
    p = batch(takes, "--out-dir", out, "--subject", shared_subject(), "--", "--refill-passes", "0", expect=0)
    check("batch: 2 takes: 2 repaired, 0 up to date" in p.stderr, "changed settings did not rerun: " + p.stderr)
    check_summary(out, names)
    # The outputs are those of `kinrepair repair` of the take alone.
    alone = fresh("alone")
    run([CLI, "-q", "repair", os.path.join(takes, "walk1.c3d"), "--subject", shared_subject(), "-o",
         os.path.join(alone, "walk1.c3d"), "--refill-passes", "0"], expect=0)
    check(read(os.path.join(alone, "walk1.c3d")) == read(os.path.join(out, "walk1.c3d")),
          "batch output differs from kinrepair repair's")


def case_neural_model_in_key():
    """With --reference neural the model file's bytes are in the key: a retrained (here: cut) model
    file repairs the take again, where the same bytes leave it up to date."""
    takes = fresh("takes")
    synth_takes(takes, [("walk1", 60, 1)])
    models = fresh("models")
    shipped = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "models", "cmu41.krnn")
    shutil.copyfile(shipped, os.path.join(models, "cmu41.krnn"))
    env = dict(os.environ, KINREPAIR_MODEL_DIR=models)
    out = os.path.join(WORK, CASE, "out")
    shutil.rmtree(out, ignore_errors=True)
    args = [CLI, "batch", takes, "--out-dir", out, "--subject", shared_subject(), "--", "--reference", "neural"]
    run(args, expect=0, env=env)
    # The same bytes written again (a new modification time): up to date.
    shutil.copyfile(shipped, os.path.join(models, "cmu41.krnn"))
    p = run(args, expect=0, env=env)
    check("batch: 1 takes: 0 repaired, 1 up to date" in p.stderr, "same model, not up to date: " + p.stderr)
    # Other bytes: the take again (and the repair fails on the cut file, recorded as failed).
    with open(os.path.join(models, "cmu41.krnn"), "r+b") as f:
        f.truncate(1000)
    p = run(args, expect=1, env=env)
    check("0 repaired, 0 up to date, 1 failed" in p.stderr, "a changed model file did not rerun: " + p.stderr)
    # A damaged model is a clear error of the commands that use it (it once aborted every command).
    p = run([CLI, "repair", os.path.join(takes, "walk1.c3d"), "-o", os.path.join(models, "r.c3d"), "--subject",
             shared_subject(), "--reference", "neural"], expect=1, env=env)
    check("--reference neural:" in p.stderr and "cmu41.krnn" in p.stderr and "terminate" not in p.stderr, p.stderr)
    check(not os.path.exists(os.path.join(models, "r.c3d")), "a failed repair wrote its output")
    run([CLI, "-q", "info", os.path.join(takes, "walk1.c3d")], expect=0, env=env)


def case_another_batch_holds_a_take():
    """A take whose lock another batch holds (here: this test, with flock like a batch) is left to it:
    the rest repaired, that take neither repaired nor recorded, the batch says so and exits non-zero;
    once the lock is free the next run repairs just that take."""
    import fcntl
    takes = fresh("takes")
    synth_takes(takes, [("walk1", 60, 1), ("walk2", 70, 2)])
    out = os.path.join(WORK, CASE, "out")
    shutil.rmtree(out, ignore_errors=True)
    state = os.path.join(out, ".kinrepair-batch")
    os.makedirs(state)
    with open(os.path.join(state, "walk1.lock"), "w") as held:
        fcntl.flock(held, fcntl.LOCK_EX | fcntl.LOCK_NB)
        p = batch(takes, "--out-dir", out, "--subject", shared_subject(), expect=1)
        check("walk1.c3d: being repaired by another batch" in p.stderr, "the held take is not named: " + p.stderr)
        check("1 repaired, 0 up to date, 0 failed, 1 left to another batch" in p.stderr, p.stderr)
        check("run again once it has finished" in p.stderr, p.stderr)
        check(not os.path.exists(os.path.join(out, "walk1.c3d")), "the held take was repaired")
        check(not os.path.exists(os.path.join(state, "walk1.record.json")), "the held take was recorded")
        check(os.path.exists(os.path.join(out, "walk2.c3d")), "the other take was not repaired")
    p = batch(takes, "--out-dir", out, "--subject", shared_subject(), expect=0)
    check("batch: 2 takes: 1 repaired, 1 up to date, 0 failed" in p.stderr, p.stderr)
    check_summary(out, ["walk1", "walk2"])
    no_partial_files(out)


def case_gltf():
    """--gltf: each take's .glb as `kinrepair repair --gltf` writes it, in the records and the key."""
    takes = fresh("takes")
    synth_takes(takes, [("walk1", 60, 1), ("walk2", 70, 2)])
    out = os.path.join(WORK, CASE, "out")
    shutil.rmtree(out, ignore_errors=True)
    names = ["walk1", "walk2"]
    batch(takes, "--out-dir", out, "--subject", shared_subject(), "--gltf", expect=0)
    alone = fresh("alone")
    run([CLI, "-q", "repair", os.path.join(takes, "walk1.c3d"), "--subject", shared_subject(), "-o",
         os.path.join(alone, "walk1.c3d"), "--gltf", os.path.join(alone, "walk1.glb")], expect=0)
    check(read(os.path.join(alone, "walk1.glb")) == read(os.path.join(out, "walk1.glb")),
          "batch .glb differs from kinrepair repair --gltf's")
    check(read(os.path.join(out, "walk2.glb"))[:4] == b"glTF", "walk2.glb is not a glTF binary")
    record = json.loads(read(os.path.join(out, ".kinrepair-batch", "walk1.record.json")))
    check("walk1.glb" in record["outputs"], "the record does not list the .glb: " + json.dumps(record))
    check_summary(out, names)
    # Up to date with --gltf; a damaged .glb is made again; without --gltf the settings changed.
    p = batch(takes, "--out-dir", out, "--subject", shared_subject(), "--gltf", expect=0)
    check("2 takes: 0 repaired, 2 up to date" in p.stderr, "rerun with --gltf did not skip: " + p.stderr)
    with open(os.path.join(out, "walk2.glb"), "ab") as f:
        f.write(b"x")
    p = batch(takes, "--out-dir", out, "--subject", shared_subject(), "--gltf", expect=0)
    check("2 takes: 1 repaired, 1 up to date" in p.stderr, "damaged .glb not redone: " + p.stderr)
    p = batch(takes, "--out-dir", out, "--subject", shared_subject(), expect=0)
    check("2 takes: 2 repaired, 0 up to date" in p.stderr, "dropping --gltf did not rerun: " + p.stderr)
    # A path of its own after -- would be one file for every take: refused.
    p = batch(takes, "--out-dir", out, "--subject", shared_subject(), "--", "--gltf", "x.glb", expect=1)
    check("--gltf is set per take by the batch" in p.stderr, p.stderr)


def case_manifest():
    takes = fresh("takes")
    synth_takes(takes, [("a", 60, 3)])
    os.makedirs(os.path.join(takes, "other"))
    shutil.copy(os.path.join(takes, "a.c3d"), os.path.join(takes, "other", "a.c3d"))
    m = os.path.join(takes, "list.csv")
    with open(m, "w") as f:
        f.write("take,subject,name\n# comment\na.c3d,{0},first\nother/a.c3d,{0},second\n".format(shared_subject()))
    out = fresh("out")
    batch(m, "--out-dir", out, "-j", "2", expect=0)
    check_summary(out, ["first", "second"])
    check(read(os.path.join(out, "first.c3d")) == read(os.path.join(out, "second.c3d")), "same take, other bytes")
    # The text form, and a take listed that is not there: recorded, the other done.
    t = os.path.join(takes, "list.txt")
    with open(t, "w") as f:
        f.write("a.c3d {0}\nmissing.c3d {0}\n".format(shared_subject()))
    out2 = fresh("out2")
    p = batch(t, "--out-dir", out2, expect=1)
    check("missing.c3d" in p.stderr, p.stderr)
    summary = check_summary(out2, ["a", "missing"], {"missing": "failed"})
    error = [t for t in summary["takes"] if t["name"] == "missing"][0]["error"]
    check("missing.c3d" in error and "cannot open" in error, "the summary does not say why: " + error)


def case_bad_input():
    takes = fresh("takes")
    out = os.path.join(WORK, CASE, "out")
    m = os.path.join(takes, "m.txt")
    with open(m, "w") as f:
        f.write("a.c3d\n\nb.c3d cmu41 extra\n")
    p = batch(m, "--out-dir", out, expect=1)
    check("m.txt: line 3: more than TAKE and SUBJECT" in p.stderr, p.stderr)
    with open(m, "w") as f:
        f.write("a.c3d nosuch\n")
    p = batch(m, "--out-dir", out, expect=1)
    check("line 1" in p.stderr and "nosuch" in p.stderr, p.stderr)
    p = batch(os.path.join(takes, "none.csv"), "--out-dir", out, expect=1)
    check("none.csv: no such file or folder" in p.stderr, p.stderr)
    synth_takes(takes, [("a", 60, 1)])
    p = batch(takes, "--out-dir", out, "--", "--refil-passes", "0", expect=1)
    check("repair options after --" in p.stderr and "refil-passes" in p.stderr, p.stderr)
    check(not os.path.exists(os.path.join(out, "a.c3d")), "repaired despite bad options")
    p = batch(takes, os.path.join(takes, "a.c3d"), "--out-dir", out, expect=1)
    check("one folder or manifest, not also" in p.stderr, p.stderr)
    p = batch(takes, "--out-dir", out, "--", "--json", "x.json", expect=1)
    check("--json is set per take by the batch" in p.stderr, p.stderr)
    afile = os.path.join(takes, "afile")
    open(afile, "w").close()
    p = batch(takes, "--out-dir", afile, expect=1)
    check("names a file, not a folder" in p.stderr, p.stderr)
    # The outputs of a take inside its own folder would be the input itself.
    p = batch(takes, "--out-dir", takes, expect=1)
    check("would overwrite the input" in p.stderr, p.stderr)
    check(read(os.path.join(takes, "a.c3d"))[:2] != b"", "input damaged")


def case_slurm_scripts():
    """--slurm's scripts, run by sh here without Slurm (#SBATCH lines are comments): the shards and the
    summary job give the outputs of a plain local run."""
    takes = fresh("takes")
    synth_takes(takes, [("s1", 100, 1), ("s2", 50, 2), ("s3", 60, 3)])
    names = ["s1", "s2", "s3"]
    local = fresh("local")
    batch(takes, "--out-dir", local, "--subject", shared_subject(), "--", "--refill-passes", "0", expect=0)
    out = fresh("slurm out")  # a space: the scripts quote their paths
    p = batch("--sbatch=--partition=debug", takes, "--out-dir", out, "--subject", shared_subject(), "--slurm", "--shards", "2",
              "--sbatch=--time=10", "--", "--refill-passes", "0", expect=0)
    check("wrote 2 shards of 3 takes (210 frames)" in p.stdout, p.stdout)
    sd = os.path.join(out, "slurm")
    # By frames: the 100-frame take alone, the other two together.
    shard0 = read(os.path.join(sd, "shard-000.csv"), "r").splitlines()
    shard1 = read(os.path.join(sd, "shard-001.csv"), "r").splitlines()
    check(len(shard0) == 2 and "s1.c3d" in shard0[1], "shard 0: {}".format(shard0))
    check(len(shard1) == 3, "shard 1: {}".format(shard1))
    array = read(os.path.join(sd, "array.sbatch"), "r")
    check("#SBATCH --array=0-1" in array and os.path.realpath(CLI) in array, array)
    merge = read(os.path.join(sd, "merge.sbatch"), "r")
    for script in (array, merge):
        check("#SBATCH --partition=debug\n#SBATCH --time=10\n" in script, "no --sbatch lines:\n" + script)
    for task in (0, 1):
        run(["sh", os.path.join(sd, "array.sbatch")], expect=0, env=dict(os.environ, SLURM_ARRAY_TASK_ID=str(task)))
    check(not os.path.exists(os.path.join(out, "summary.json")), "an array task wrote the summary")
    run(["sh", os.path.join(sd, "merge.sbatch")], expect=0)
    check_summary(out, names)
    compare_take_outputs(local, out, names)


def case_index_sorts_in_chromium():
    """index.html in headless chromium: the table sorts by a column, both ways, by number."""
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    if not chromium:
        print("skipped: chromium not found (scripts/install-deps.sh installs it with the test dependencies)")
        sys.exit(77)
    takes = fresh("takes")
    synth_takes(takes, [("long", 100, 1), ("short", 50, 2), ("mid", 70, 3)])
    with open(os.path.join(takes, "broken.c3d"), "wb") as f:
        f.write(b"not a c3d")
    out = fresh("out")
    batch(takes, "--out-dir", out, "--subject", shared_subject(), expect=1)
    # A page beside index.html that loads it in a frame, clicks the "frames" head twice and writes
    # the takes' order after each click into its own body, which --dump-dom prints.
    probe = os.path.join(out, "probe.html")
    with open(probe, "w") as f:
        f.write("""<!DOCTYPE html><html><body><iframe id="f" src="index.html"></iframe><pre id="r"></pre><script>
document.getElementById('f').onload = function () {
  var d = this.contentDocument, r = [];
  var order = function () {
    return Array.prototype.map.call(d.getElementById('takes').tBodies[0].rows,
                                    function (row) { return row.cells[0].getAttribute('data-v'); }).join(',');
  };
  r.push('initial=' + order());
  var frames = d.getElementById('takes').tHead.rows[0].cells[2];
  frames.click(); r.push('up=' + order());
  frames.click(); r.push('down=' + order());
  document.getElementById('r').textContent = r.join(' ');
};
</script></body></html>""")
    p = run([chromium, "--headless", "--no-sandbox", "--disable-gpu", "--allow-file-access-from-files",
             "--virtual-time-budget=5000", "--dump-dom", "file://" + probe], timeout=120)
    got = dict(kv.split("=", 1) for kv in p.stdout.split('<pre id="r">', 1)[-1].split("</pre>", 1)[0].split())
    check("up" in got, "chromium gave no result:\n" + p.stdout[-2000:] + p.stderr[-2000:])
    # Worst first: the failed take, then by share filled; by frames up: short, mid, long (the failed
    # take has none: last); down: long, mid, short, then the failed take.
    check(got["initial"].split(",")[0] == "broken", "not worst first: " + got["initial"])
    check(got["up"] == "short,mid,long,broken", "sorted up by frames: " + got["up"])
    check(got["down"] == "long,mid,short,broken", "sorted down by frames: " + got["down"])


def wait_for_records(out, count, proc, timeout=600):
    """Waits until `count` takes have records (or the process ended)."""
    state = os.path.join(out, ".kinrepair-batch")
    end = time.time() + timeout
    while time.time() < end:
        n = records(state)
        if n >= count or proc.poll() is not None:
            return n
        time.sleep(0.02)
    fail("timed out waiting for {} records".format(count))


def records(state):
    n = 0
    for _, _, files in os.walk(state):
        n += len([f for f in files if f.endswith(".record.json")])
    return n


def case_killed_twice_equals_uninterrupted():
    """Every take of the shared data folder (98 files: the three real takes, every C3D and TRC test file;
    16 of them cannot be repaired and are recorded failed), run once uninterrupted and once killed
    twice and resumed: the same outputs, the same failures, nothing half written."""
    if not os.path.isdir(os.path.join(DATA, "takes")):
        print("skipped: no real data at " + DATA)
        sys.exit(77)
    work = fresh("work")
    whole = os.path.join(work, "whole")
    t0 = time.time()
    p = batch(DATA, "--out-dir", whole, "-j", "2")
    check(p.returncode in (0, 1), "the batch itself failed:\n" + p.stderr[-3000:])
    print("uninterrupted: {:.1f} s".format(time.time() - t0))
    summary = json.loads(read(os.path.join(whole, "summary.json")))
    names = [t["name"] for t in summary["takes"]]
    statuses = {t["name"]: t["status"] for t in summary["takes"]}
    done = [n for n in names if statuses[n] == "done"]
    check(len(done) >= 3 and "takes/cmu-01_01/01_01" in done, "the real takes were not repaired: {}".format(done))
    for n in names:
        if statuses[n] == "failed":
            check(not os.path.exists(os.path.join(whole, n + ".c3d")), n + ": failed, yet it has outputs")
    check_summary(whole, names, statuses)

    out = os.path.join(work, "killed")
    state = os.path.join(out, ".kinrepair-batch")
    # Killed twice: with SIGKILL once a fifth of the takes have records, with SIGTERM at half of them;
    # each time with repairs in progress. Then resumed to the end.
    for sig, fraction in ((signal.SIGKILL, 0.2), (signal.SIGTERM, 0.5)):
        proc = subprocess.Popen([CLI, "batch", DATA, "--out-dir", out, "-j", "2"], stdout=subprocess.DEVNULL,
                                stderr=subprocess.PIPE)
        n = wait_for_records(out, int(fraction * len(names)), proc)
        check(proc.poll() is None, "the batch ended before it could be killed ({} records)".format(n))
        proc.send_signal(sig)
        proc.wait()
        time.sleep(0.2)  # the repairs die with it (PR_SET_PDEATHSIG)
        no_partial_files(out)
        print("killed with {} after {} of {} takes".format(signal.Signals(sig).name, records(state), len(names)))
        check(records(state) < len(names), "every take was done before the kill: the test killed nothing")
    p = batch(DATA, "--out-dir", out, "-j", "2")
    check(p.returncode == (0 if len(done) == len(names) else 1), "resumed run: exit {}\n{}".format(p.returncode, p.stderr[-3000:]))
    check(" up to date" in p.stderr, p.stderr[-2000:])
    no_partial_files(out)
    compare_take_outputs(whole, out, done)
    check_summary(out, names, statuses)
    s_out = json.loads(read(os.path.join(out, "summary.json")))
    for a, b in zip(summary["takes"], s_out["takes"]):
        a.pop("seconds", None)
        b.pop("seconds", None)
    check(summary["takes"] == s_out["takes"], "the summaries differ beyond the timings")
    print("{} takes: {} done, {} failed, equal".format(len(names), len(done), len(names) - len(done)))


CASES = {
    "setup": case_setup,
    "resume_skip_fail_retry": case_resume_skip_fail_retry,
    "redo_what_changed": case_redo_what_changed,
    "neural_model_in_key": case_neural_model_in_key,
    "another_batch_holds_a_take": case_another_batch_holds_a_take,
    "gltf": case_gltf,
    "manifest": case_manifest,
    "bad_input": case_bad_input,
    "slurm_scripts": case_slurm_scripts,
    "index_sorts_in_chromium": case_index_sorts_in_chromium,
    "killed_twice_equals_uninterrupted": case_killed_twice_equals_uninterrupted,
}

if __name__ == "__main__":
    start = time.time()
    CASES[CASE]()
    print("passed: {} ({:.1f} s)".format(CASE, time.time() - start))
