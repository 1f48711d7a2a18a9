#!/usr/bin/env python3
"""Compares two output folders of `dam_break` or `convergence` file by file, bit for bit,
except for what measures the machine (and the nesting of `params` in summary.json: its
leaves are compared by name) rather than the numerics: wall-clock fields of
summary.json (wall_s, particle_steps_per_s, step_s, timings_s, cpu_steal), the timing files
(timings.csv/png, gpu.json), timing columns of the convergence CSVs (names ending in _ns,
_ns_per_point, _s) and of Markdown tables, and `Run: … s` lines. Keys present only in the second folder's JSON are listed as new fields, not
differences.

    python3 experiments/same_outputs.py BEFORE AFTER      # exit 0: identical

Used for refactors that must not change results (issue 11)."""
import csv, io, json, os, sys

TIMING_KEYS = {"wall_s", "particle_steps_per_s", "step_s", "timings_s", "cpu_steal"}
TIMING_FILES = {"timings.csv", "timings.png", "gpu.json"}


def timing_col(name):
    return name.endswith(("_ns", "_ns_per_point", "_s", "_ms"))


def leaves(d):
    """The leaf values of a nested dict by key name (the run parameters moved into tables)."""
    out = {}
    for k, v in d.items():
        if isinstance(v, dict):
            out.update(leaves(v))
        else:
            out[k] = v
    return out


def cmp_json(a, b, path, out):
    if path.endswith(".params") and isinstance(a, dict) and isinstance(b, dict):
        a, b = leaves(a), leaves(b)
    if isinstance(a, dict) and isinstance(b, dict):
        for k in a:
            if k in TIMING_KEYS:
                continue
            if k not in b:
                out.append(f"{path}.{k}: missing in AFTER")
            else:
                cmp_json(a[k], b[k], f"{path}.{k}", out)
        for k in b:
            if k not in a:
                print(f"  new field {path}.{k}")
    elif a != b:
        out.append(f"{path}: {str(a)[:80]} != {str(b)[:80]}")


def cmp_csv(pa, pb, out, rel):
    ra = list(csv.reader(open(pa)))
    rb = list(csv.reader(open(pb)))
    if not ra or not rb or ra[0] != rb[0] or len(ra) != len(rb):
        out.append(f"{rel}: header or row count differs")
        return
    keep = [i for i, n in enumerate(ra[0]) if not timing_col(n)]
    for k, (x, y) in enumerate(zip(ra, rb)):
        if [x[i] for i in keep if i < len(x)] != [y[i] for i in keep if i < len(y)]:
            out.append(f"{rel}: row {k} differs")
            return


def masked_md(path):
    """A Markdown file with its timings masked: `Run: … s` lines, and the cells of table
    columns whose header names a time (`ns`, `ms`, `(s)`)."""
    out, timing_cols = [], set()
    for line in open(path).read().splitlines():
        if line.lstrip("- ").startswith("Run:"):
            continue
        if line.startswith("|"):
            cells = line.split("|")
            if any("ns" in c or " ms" in c or "(s)" in c for c in cells):
                timing_cols = {i for i, c in enumerate(cells) if "ns" in c or " ms" in c or "(s)" in c}
            elif not set(line) <= set("|-: "):
                cells = [("*" if i in timing_cols else c.strip()) for i, c in enumerate(cells)]
                line = "|".join(cells)
        else:
            timing_cols = set()
        out.append(line)
    return out


def main(a, b):
    diffs = []
    for root, _, files in os.walk(a):
        for f in sorted(files):
            pa = os.path.join(root, f)
            rel = os.path.relpath(pa, a)
            pb = os.path.join(b, rel)
            if f in TIMING_FILES:
                continue
            if not os.path.exists(pb):
                diffs.append(f"{rel}: missing in AFTER")
                continue
            if open(pa, "rb").read() == open(pb, "rb").read():
                continue
            if f.endswith(".md"):
                if masked_md(pa) != masked_md(pb):
                    diffs.append(f"{rel}: differs outside its timing lines and columns")
            elif f.endswith(".json"):
                cmp_json(json.load(open(pa)), json.load(open(pb)), rel, diffs)
            elif f.endswith(".csv"):
                cmp_csv(pa, pb, diffs, rel)
            else:
                diffs.append(f"{rel}: bytes differ")
    for d in diffs:
        print("DIFF", d)
    print("identical (timings excepted)" if not diffs else f"{len(diffs)} differences")
    return 1 if diffs else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1], sys.argv[2]))
