#!/usr/bin/env python3
"""Writes docs/figures/beyond-the-paper.md from the tables the four channel sweeps produced.

Every number on the page, and every statement about numbers (which intervals overlap, which include 0,
which levels cross 5 %), is computed here from the files scripts/docs-figures.sh stores in
docs/figures/beyond-the-paper/SWEEP/: channel_sweep.csv, crossover.csv, report.md (its settings, warnings
and Q(B) tables) and, for the rate sweep, link_summary.csv (made by the `links` command below from the
campaign's link_performance.csv). Usage (from the repository):
    python3 scripts/beyond-the-paper.py write [FOLDER]   # FOLDER: docs/figures (default)
    python3 scripts/beyond-the-paper.py check [FOLDER]   # exit 1 if the page differs from what it gives
    python3 scripts/beyond-the-paper.py links LINK_PERFORMANCE_CSV OUT_CSV
"""
import csv
import difflib
import os
import re
import sys
import textwrap

SWEEPS = ["loss", "burst", "delay", "rate"]
ALLOCATORS = ["ACBBA", "PI", "HIPC"]
OBJECTIVES = ["J_sum", "J_max"]


# ---------------------------------------------------------------------------------------------------
# Reading the stored tables.

def read_csv(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def num(s):
    return None if s in ("", "NA") else float(s)


def read_report(path):
    """The settings table, the warnings and the Q(B) tables of an analysis report."""
    settings, warnings, q = {}, [], {}
    section, qkey, qcols = None, None, None
    with open(path) as f:
        for line in f:
            line = line.rstrip("\n")
            if line.startswith("## "):
                section = line[3:]
                continue
            if line.startswith("### ") and section and section.startswith("3. Q(B)"):
                alloc, obj = line[4:].split(", ")
                qkey, qcols = (alloc, obj), None
                q[qkey] = {}
                continue
            if section == "Settings and input" and line.startswith("| ") and not line.startswith("| item"):
                cells = [c.strip() for c in line.strip("|").split("|")]
                settings[cells[0]] = cells[1]
            elif section == "Warnings" and line.startswith("- "):
                warnings.append(line[2:])
            elif qkey and line.startswith("| B |"):
                qcols = [c.strip() for c in line.strip("|").split("|")][1:]
            elif qkey and qcols and re.match(r"^\| \d+ \|", line):
                cells = [c.strip() for c in line.strip("|").split("|")]
                b = int(cells[0])
                for col, cell in zip(qcols, cells[1:]):
                    m = re.match(r"^([+-]?\d+\.\d+) \[", cell)
                    if m:
                        q[qkey].setdefault(col, {})[b] = float(m.group(1))
    return settings, warnings, q


class Sweep:
    def __init__(self, folder, name):
        d = os.path.join(folder, "beyond-the-paper", name)
        self.name = name
        self.rows = {}
        for r in read_csv(os.path.join(d, "channel_sweep.csv")):
            self.rows.setdefault((r["allocator"], r["objective"]), []).append(r)
        for k in self.rows:
            self.rows[k].sort(key=lambda r: float(r["severity"]))
        self.cross = {(r["allocator"], r["objective"], r["event"]): r
                      for r in read_csv(os.path.join(d, "crossover.csv"))}
        self.settings, self.warnings, self.q = read_report(os.path.join(d, "report.md"))
        links = os.path.join(d, "link_summary.csv")
        self.links = read_csv(links) if os.path.exists(links) else None
        self.threshold = float(self.settings["crossover threshold on R"].split()[0])

    def levels(self):
        return self.rows[(ALLOCATORS[0], "J_sum")]


# ---------------------------------------------------------------------------------------------------
# Words for numbers.

def g(x):
    """A number as the tables' levels print: 0.05, 1, 2.5."""
    return ("%.6g" % x)


def level_name(sweep, sev):
    sev = float(sev)
    if sweep == "loss":
        return "p = " + g(sev)
    if sweep == "burst":
        return "ideal" if sev == 0 else "burst " + g(sev)
    if sweep == "delay":
        return g(sev) + " s"
    if sweep == "rate":
        return "unlimited" if sev == 0 else g(1000.0 / sev) + " B/s"
    raise ValueError(sweep)


def level_short(sweep, sev):
    """A level as an interval end or in a list: the number and, for delay and rate, its unit."""
    sev = float(sev)
    if sweep in ("loss", "burst"):
        return g(sev)
    return level_name(sweep, sev)


def level_list(sweep, sevs):
    """The levels of a sweep in order, the quantity named once: p = 0, 0.05, ...; 0.04, 0.25, 1, 2 s."""
    sevs = [float(x) for x in sevs]
    if sweep == "loss":
        return "p = " + ", ".join(g(x) for x in sevs)
    if sweep == "burst":
        words = ["ideal" if x == 0 else g(x) for x in sevs]
        first = next(i for i, x in enumerate(sevs) if x != 0)
        words[first] = "burst " + words[first]
        return ", ".join(words)
    if sweep == "delay":
        return ", ".join(g(x) for x in sevs) + " s"
    return ", ".join("unlimited" if x == 0 else g(1000.0 / x) for x in sevs) + " B/s"


def share_text(x):
    """A share of the bootstrap resamples in words."""
    x = float(x)
    if x == 0:
        return "in no resample"
    if x < 0.001:
        return "in fewer than 0.1 % of resamples"
    return "in %.1f %% of resamples" % (100 * x)


def pct(x, digits=1):
    return "%+.*f %%" % (digits, x)


def ci(lo, hi, digits=1):
    return "[%+.*f, %+.*f]" % (digits, lo, digits, hi)


def r_text(r):
    return "%s %s" % (pct(float(r["R_pct"])), ci(float(r["R_lo"]), float(r["R_hi"])))


def join_words(items):
    items = list(items)
    if len(items) <= 1:
        return "".join(items)
    return ", ".join(items[:-1]) + " and " + items[-1]


def level_of(sweep, cross_row, key):
    """A crossover level in words; `not reached` for none."""
    v = cross_row[key]
    return "not reached" if v == "NA" else level_name(sweep, v)


def interval_of(sweep, cross_row):
    """A crossover level's bootstrap interval, e.g. [0.05, 0.1] or [1 s, not reached]."""
    ends = ["not reached" if cross_row[k] == "NA" else level_short(sweep, cross_row[k])
            for k in ("level_lo", "level_hi")]
    return "[%s, %s]" % tuple(ends)


def overlap(a, b):
    return float(a["R_lo"]) <= float(b["R_hi"]) and float(b["R_lo"]) <= float(a["R_hi"])


# ---------------------------------------------------------------------------------------------------
# The statements.

def allocator_bullet(s, alloc, obj):
    """One allocator and objective under one sweep: references, crossovers, R and what its intervals say."""
    rows = s.rows[(alloc, obj)]
    ref = rows[0]
    tested = rows[1:]
    b0 = ref["B_ref"]
    refs = ", ".join(r["B_ref"] for r in rows)
    stab = [float(r["bootstrap_stability"]) for r in rows]
    srange = "%.2f" % min(stab) if "%.2f" % min(stab) == "%.2f" % max(stab) else "%.2f-%.2f" % (
        min(stab), max(stab))
    out = ["**%s, %s**: reference B %s at %s (stability %s)." % (
        obj, alloc, refs, level_list(s.name, [r["severity"] for r in rows]), srange)]
    moves = s.cross[(alloc, obj, "reference_moves")]
    above = s.cross[(alloc, obj, "R_above_threshold")]
    if moves["level"] == "NA":
        out.append("The reference B = %s does not move (it does %s)." % (b0, share_text(moves["reached_share"])))
    else:
        out.append("It first moves at %s (interval %s)." % (level_of(s.name, moves, "level"),
                                                          interval_of(s.name, moves)))
    moved = [r for r in tested if r["B_ref"] != b0]
    if moved:
        first = [r for r in tested if r["severity"] == above["level"]]
        if above["level"] == "NA":
            out.append("Keeping B = %s never costs more than %g %% (it does %s);" % (
                b0, s.threshold, share_text(above["reached_share"])))
        else:
            out.append("Keeping B = %s costs more than %g %% first at %s (R = %s; interval %s);" % (
                b0, s.threshold, level_of(s.name, above, "level"), r_text(first[0]), interval_of(s.name, above)))
        largest = max(moved, key=lambda r: float(r["R_pct"]))
        out.append("the largest R is %s at %s." % (r_text(largest), level_name(s.name, largest["severity"])))
        zero = [r for r in moved if float(r["R_lo"]) <= 0.0]
        below = [r for r in moved if float(r["R_lo"]) < s.threshold]
        if zero:
            out.append("R's interval includes 0 at %s." % join_words(
                "%s (%s)" % (level_name(s.name, r["severity"]), r_text(r)) for r in zero))
        if below and len(below) == len(moved):
            out.append("Every interval of R (where B moved) reaches below %g %%." % s.threshold)
        elif below:
            out.append("Intervals reaching below %g %%: %s." % (s.threshold, join_words(
                level_name(s.name, r["severity"]) for r in below)))
        pairs = [(a, b) for a, b in zip(tested, tested[1:]) if a["B_ref"] != b0 and b["B_ref"] != b0]
        if pairs:
            sep = [(a, b) for a, b in pairs if not overlap(a, b)]
            ovl = [(a, b) for a, b in pairs if overlap(a, b)]

            def steps(ps):
                return join_words("%s to %s (%s, %s)" % (
                    level_name(s.name, a["severity"]), level_name(s.name, b["severity"]),
                    ci(float(a["R_lo"]), float(a["R_hi"])), ci(float(b["R_lo"]), float(b["R_hi"])))
                    for a, b in ps)
            if sep and ovl:
                out.append("Intervals at adjacent levels separate from %s; they overlap from %s." % (
                    steps(sep), steps(ovl)))
            elif sep:
                out.append("Intervals at adjacent levels separate at every step: %s." % steps(sep))
            else:
                out.append("Intervals at adjacent levels overlap at every step: %s." % steps(ovl))
        if obj == "J_sum":
            jc = [float(r["J_max_consequence_pct"]) for r in moved]
            out.append("At the J_sum reference J_max is %s to %s against B = %s." % (
                pct(min(jc)), pct(max(jc)), b0))
    else:
        out.append("So R = 0 at every level.")
    m0, m1 = float(ref["mean_at_ref"]), float(rows[-1]["mean_at_ref"])
    out.append("Mean %s at the reference B, per level: %s (%s from first to last)." % (
        obj, ", ".join("%.1f" % float(r["mean_at_ref"]) for r in rows), pct(100 * (m1 / m0 - 1))))
    return "* " + " ".join(out)


def q_bullet(s, alloc):
    """Where Q(B_max) (the longest bundle against B = 1) changes sign over the levels, on J_sum."""
    q = s.q[(alloc, "J_sum")]
    labels = [r["channel"] for r in s.levels()]
    bmax = max(q[labels[0]])
    vals = [q[c][bmax] for c in labels]
    words = ", ".join("%+.1f" % v for v in vals)
    sevs = [r["severity"] for r in s.levels()]
    turn = [i for i in range(len(vals)) if vals[i] >= 0]
    if not turn:
        tail = "negative at every level: B = %d beats B = 1 throughout" % bmax
    else:
        tail = "B = %d is first no better than B = 1 at %s" % (bmax, level_name(s.name, sevs[turn[0]]))
    return "* Q(%d) for %s, J_sum (percent against B = 1, per level): %s; %s." % (bmax, alloc, words, tail)


def loss_reference_note(loss, burst):
    """The loss sweep's reference level draws like its other levels; the burst sweep's is `ideal`."""
    diff = [a for a in ALLOCATORS
            if loss.rows[(a, "J_sum")][0]["B_ref"] != burst.rows[(a, "J_sum")][0]["B_ref"]]
    text = ("Note: the loss sweep's reference level is Bernoulli p = 0 (it draws like the other levels), not "
            "the `ideal` model of the burst and rate sweeps, whose trial streams differ")
    if not diff:
        return text + "; the J_sum reference B is the same under both for every allocator."
    return text + "; the J_sum reference B differs for %s." % join_words(
        "%s (B = %s at p = 0, stability %.2f; B = %s at `ideal`)" % (
            a, loss.rows[(a, "J_sum")][0]["B_ref"], float(loss.rows[(a, "J_sum")][0]["bootstrap_stability"]),
            burst.rows[(a, "J_sum")][0]["B_ref"]) for a in diff)


def wrap(block):
    """A paragraph or bullet wrapped to 110 columns (tables, headings and images as they are)."""
    if block.startswith(("|", "#", "!", "<")) or not block:
        return block
    body, end = (block[:-1], "\n") if block.endswith("\n") else (block, "")
    # No break inside "p = 0.1", "+0.8 %", "2 s", "400 B/s", "burst 4" (textwrap breaks at ASCII spaces only).
    body = re.sub(r" (=|%) ", lambda m: "\xa0" + m.group(1) + " ", body)
    body = re.sub(r"(=) ", "\\1\xa0", body)
    body = re.sub(r"(\d) (%|s\b|B/s)", "\\1\xa0\\2", body)
    body = re.sub(r"\b(burst|B) (\d)", "\\1\xa0\\2", body)
    indent = "  " if body.startswith("* ") else ""
    text = textwrap.fill(body, 110, subsequent_indent=indent, break_long_words=False, break_on_hyphens=False)
    return text.replace("\xa0", " ") + end


def links_paragraph(s):
    by_label = {r["channel"]: r for r in s.links}
    rows = [dict(by_label[lv["channel"]], severity=lv["severity"]) for lv in s.levels()[1:]]
    size = [float(r["bytes_per_message"]) for r in s.links]
    return ("Messages average %.0f-%.0f bytes (per channel); at %s the senders' queues drop %s of the messages (for all "
            "receivers at once) and the admitted ones wait %s on average (`link_summary.csv`, from the "
            "campaign's `link_performance.csv`)." % (
                min(size), max(size), join_words(level_name(s.name, r["severity"]) for r in rows),
                join_words("%.1f %%" % (100 * float(r["queue_drop_share"])) for r in rows),
                join_words("%.1f s" % float(r["mean_wait_s"]) for r in rows)))


def failed_paragraph(sweeps):
    out = []
    for s in sweeps:
        excl = int(s.settings["rows excluded by status (not `ok`)"])
        if not excl:
            continue
        drop = [w for w in s.warnings if w.startswith("--drop-unpaired")]
        status = [w for w in s.warnings if w.startswith("excluded ")]
        m = re.search(r"e\.g\. scenario id (\d+) absent from allocator (\S+), B = (\d+), channel (\S+)",
                      drop[0]) if drop else None
        st = re.search(r"status '([^']+)'", status[0]) if status else None
        n = re.search(r"\((\d+) scenarios\)", s.settings["primary scenario set"])
        what = ("%s, B = %s, channel `%s`, scenario %s" % (m.group(2), m.group(3), m.group(4), m.group(1))
                if m else "see its report")
        out.append("The %s sweep has %d run%s not `ok` (%s: %s); `--drop-unpaired` leaves %s out of the whole "
                   "%s-sweep analysis (%s scenarios)." % (
                       s.name, excl, "" if excl == 1 else "s", st.group(1) if st else "failed", what,
                       "scenario " + m.group(1) if m else "its scenarios", s.name, n.group(1) if n else "?"))
    return " ".join(out)


def summary(sweeps):
    """Across the sweeps: which J_sum references move (first level) and where R crosses the threshold."""
    moves, still = [], []
    for alloc in ALLOCATORS:
        where = []
        for s in sweeps:
            m = s.cross[(alloc, "J_sum", "reference_moves")]
            if m["level"] != "NA":
                where.append("%s from %s" % (s.name, level_of(s.name, m, "level")))
        if where:
            moves.append("%s (%s)" % (alloc, ", ".join(where)))
    for s in sweeps:
        who = [a for a in ALLOCATORS if s.cross[(a, "J_sum", "reference_moves")]["level"] == "NA"]
        if who:
            still.append("%s under %s" % (join_words(who), s.name))
    above = []
    for alloc in ALLOCATORS:
        where = [s.name for s in sweeps if s.cross[(alloc, "J_sum", "R_above_threshold")]["level"] != "NA"]
        above.append("%s: %s" % (alloc, ", ".join(where) if where else "none"))
    jmax = []
    for s in sweeps:
        for alloc in ALLOCATORS:
            for r in s.rows[(alloc, "J_max")][1:]:
                if r["B_ref"] != s.rows[(alloc, "J_max")][0]["B_ref"]:
                    jmax.append((s, alloc, r))
    jmax_zero = [x for x in jmax if float(x[2]["R_lo"]) <= 0.0]
    jmax_sep = [x for x in jmax if float(x[2]["R_lo"]) > 0.0]
    lines = [
        "* The J_sum reference moves for %s." % join_words(moves),
        "* It does not move for %s." % "; ".join(still) if still else "* It moves under every sweep.",
        "* R exceeds %g %% (J_sum) under: %s." % (sweeps[0].threshold, "; ".join(above)),
        "* J_max: of %d (allocator, level) pairs over the sweeps the reference differs from the reference "
        "channel's at %d; at %d of these R's interval includes 0%s." % (
            sum(len(s.rows[(a, "J_max")]) - 1 for s in sweeps for a in ALLOCATORS), len(jmax), len(jmax_zero),
            "" if not jmax_sep else "; it does not at " + join_words(
                "%s %s (%s)" % (a, level_name(s.name, r["severity"]), r_text(r)) for s, a, r in jmax_sep)),
    ]
    low = [(s, a, o, r) for s in sweeps for a in ALLOCATORS for o in OBJECTIVES for r in s.rows[(a, o)]
           if float(r["bootstrap_stability"]) < 0.7]
    lines.append("* Low stability (< 0.7: a flat Q(B) curve where the lowest-mean B is a coin toss between "
                 "neighbours) in %d of %d (allocator, objective, level) cases." % (
                     len(low), sum(len(s.rows[(a, o)]) for s in sweeps for a in ALLOCATORS for o in OBJECTIVES)))
    return lines


# ---------------------------------------------------------------------------------------------------
# The page.

SECTIONS = {
    "loss": ("Loss level (Bernoulli p)", "p"),
    "burst": ("Burst length at mean loss 0.25 (Gilbert-Elliott)", "burst length"),
    "delay": ("Delay (no loss)", "delay"),
    "rate": ("Bandwidth (per-sender rate limit, queue of 20)", "rate"),
}
CHANNELS = {
    "loss": "Bernoulli p = 0 (reference), 0.05, 0.1, 0.15, 0.25, 0.35, 0.5",
    "burst": "ideal (0); Gilbert-Elliott mean loss 0.25, mean burst 1, 2, 4, 8 messages",
    "delay": "no loss, delay mean 0.04 s (reference), 0.25, 1, 2 s",
    "rate": "ideal (0); 400, 200, 100, 50 bytes/s per sender, queue 20 (severity = s per kB: 2.5, 5, 10, 20)",
}


def page(folder):
    sweeps = [Sweep(folder, n) for n in SWEEPS]
    st = sweeps[0].settings
    o = []
    o.append("# Beyond the paper: how the best bundle length moves with loss level, burst length, delay and "
             "bandwidth\n")
    o.append("<!-- Written by scripts/beyond-the-paper.py from the tables in beyond-the-paper/; "
             "edit the script, not this page. -->\n")
    o.append("The study tested one loss level (independent 25 %% per receiver). These four sweeps vary the channel "
             "over the same paired ten-target scenarios, the allocators %s and B in {%s}, with the study's "
             "settings (legacy blocked-goal rule, seed = trial id). `bash scripts/docs-figures.sh` runs all four "
             "in-process (`mrtb campaign configs/campaigns/X-sweep.yaml --transport inproc`), analyses each "
             "(`mrtb analyze runs/X-sweep --channels ... --axis-label ...`, the exact lines in the script; %s "
             "paired bootstrap resamples, seed %s; definitions in [../analysis.md](../analysis.md), section 8), "
             "copies the reports, tables and figures linked below into this folder and writes this page from "
             "them (`python3 scripts/beyond-the-paper.py write`; a test checks that the page is what the script "
             "gives). Per sweep, the folder holds the three figures, `channel_sweep.csv` (B_ref, stability, R "
             "and its J_max consequence per channel), `crossover.csv` and the full `report.md`.\n" % (
                 join_words(st["allocators"].split(", ")), st["tested B"], "{:,}".format(
                     int(st["bootstrap resamples"])), st["analysis seed"]))
    o.append("| sweep | channels (severity) | runs | not ok | folder |")
    o.append("|---|---|---:|---:|---|")
    for s in sweeps:
        runs = int(s.settings["data rows read / used"].split(" / ")[0])
        o.append("| %s | %s | %s | %s | [%s/](beyond-the-paper/%s/report.md) |" % (
            s.name, CHANNELS[s.name], "{:,}".format(runs), s.settings["rows excluded by status (not `ok`)"],
            s.name, s.name))
    o.append("")
    o.append(failed_paragraph(sweeps) + " \"Reference B\" is the lowest-mean B; \"R\" is the cost, under a "
             "channel, of keeping the reference channel's B instead of that channel's own reference (percent, "
             "95 % interval, references held at their full-sample values; the reports add the interval with "
             "both re-selected); \"moves\" is the first level at which the reference B differs from the "
             "reference channel's; \"stability\" is the share of resamples with the same lowest-mean B; \"J_max "
             "is X against B = b\" is the J_max consequence of the J_sum reference. Intervals that \"separate\" "
             "do not overlap.\n")
    for s in sweeps:
        title, what = SECTIONS[s.name]
        o.append("## %s\n" % title)
        o.append("![reference B against %s](beyond-the-paper/%s/fig_sweep_references.png)" % (what, s.name))
        o.append("![R against %s](beyond-the-paper/%s/fig_sweep_cost.png)" % (what, s.name))
        if s.name == "loss":
            o.append("![Q(B) per p](beyond-the-paper/%s/fig_sweep_q_curves.png)" % s.name)
        o.append("")
        if s.links:
            o.append(links_paragraph(s) + "\n")
        for alloc in ALLOCATORS:
            o.append(allocator_bullet(s, alloc, "J_sum"))
        for alloc in ALLOCATORS:
            o.append(allocator_bullet(s, alloc, "J_max"))
        for alloc in ALLOCATORS:
            o.append(q_bullet(s, alloc))
        if s.name == "loss":
            o.append("")
            o.append(loss_reference_note(s, sweeps[1]))
        o.append("")
    o.append("## What moves, what does not\n")
    o.extend(summary(sweeps))
    o.append("* Limits: one scenario family (19x19 grid, 4 robots, 10 targets), virtual time (delays and queues "
             "in simulated seconds), loss drawn from the trial stream (`decisions: sequenced`), one seed per "
             "scenario, and the crossover is located only on the tested grid of levels.")
    return "\n".join(wrap(b) for b in o) + "\n"


def links(src, dst):
    """Per rate channel: bytes per published message, share dropped by the sender's queue, mean wait of the
    admitted messages (the link rows of every trial summed)."""
    acc = {}
    with open(src, newline="") as f:
        for r in csv.DictReader(f):
            if r["status"] != "ok":
                continue
            a = acc.setdefault(r["channel"], [0, 0, 0, 0.0])
            a[0] += int(r["messages_sent"])
            a[1] += int(r["bytes_sent"])
            a[2] += int(r["messages_queue_dropped"])
            a[3] += float(r["rate_delay_s_total"])
    with open(dst, "w", newline="") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(["channel", "bytes_per_message", "queue_drop_share", "mean_wait_s"])
        for ch, (sent, nbytes, qd, wait) in sorted(acc.items()):
            w.writerow([ch, "%.4f" % (nbytes / sent), "%.6f" % (qd / sent),
                        "%.4f" % (wait / (sent - qd) if sent > qd else 0.0)])


def main(argv):
    if len(argv) >= 2 and argv[1] in ("write", "check"):
        folder = argv[2] if len(argv) > 2 else "docs/figures"
        text = page(folder)
        path = os.path.join(folder, "beyond-the-paper.md")
        if argv[1] == "write":
            with open(path, "w") as f:
                f.write(text)
            return 0
        with open(path) as f:
            have = f.read()
        if have == text:
            return 0
        sys.stderr.write("beyond-the-paper: %s differs from what scripts/beyond-the-paper.py writes from the "
                         "tables (run `python3 scripts/beyond-the-paper.py write`):\n" % path)
        sys.stderr.writelines(difflib.unified_diff(have.splitlines(True), text.splitlines(True), path, "generated"))
        return 1
    if len(argv) == 4 and argv[1] == "links":
        links(argv[2], argv[3])
        return 0
    sys.stderr.write(__doc__)
    return 2


if __name__ == "__main__":
    sys.exit(main(sys.argv))
