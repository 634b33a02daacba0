#!/usr/bin/env python3
"""Decide the paper's claims from the per-run figures of `lhvp eval`.

Reads only `results.json`'s `config` and `runs` (each run's spec and its
exact coverage), never the `claims` that the binary under test computed,
and decides every claim again with the Python standard library:

  see_nearest    lhvp covers more than see-nearest in every layout and path
                 of the coverage study (mean over seeds, all images), under
                 the configuration's gain weighting
  voxels_nearest the same with lhvp under the paper's gain (`voxels`), the
                 coverage study's row of its own
  filter_all     per layout: the reach filter raises coverage, all images
                 (ablation: lhvp > lhvp-nofilter)
  filter_vp      the same on viewpoint images only
  slower_base    per layout: the slowest v_base of the sweep covers at least
                 as much as the fastest, within one point (the other
                 parameters at their defaults)
  shorter_step   per layout: the shortest T_step of the sweep covers at
                 least as much as the longest, within one point
  faster_eef     per layout: the fastest v_eef of the sweep covers at least
                 as much as the slowest, within one point
  no_stop_rate   not stopping has the higher coverage rate (coverage per
                 second of patrol) on every layout and path
  realworld      at the paper's real-world settings, lhvp covers more than
                 see-nearest on every layout, path and T_step

and one sanity check that is no claim of the paper, since viewpoint frames
are a subset of all frames: all images >= viewpoint images in every run.

Exit status: 0 when every asserted claim holds and the sanity check passes,
1 when one does not, 2 when the file cannot be read or has no claim to
decide. `--unreproduced ID` (repeatable) reports a claim without asserting
it; `--min-claims N` fails when fewer than N claims are asserted.
`--compare` also fails when the verdicts in the file's `claims` (the
binary's) differ from these.

Usage: claims_check.py RESULTS_JSON [--unreproduced ID]... [--min-claims N]
                       [--compare] [--json]
"""

import argparse
import json
import sys

# The claim ids, and the words of the binary's claim each one matches
# (for --compare).
IDS = ["see_nearest", "voxels_nearest", "filter_all", "filter_vp", "slower_base",
       "shorter_step", "faster_eef", "no_stop_rate", "realworld"]
BINARY_WORDS = {
    "see_nearest": "LHVP covers more than see-nearest on every layout and path",
    "voxels_nearest": "(the paper's gain",
    "filter_all": "reach filter raises executed coverage (all images)",
    "filter_vp": "reach filter raises executed coverage (viewpoint images)",
    "slower_base": "slower base",
    "shorter_step": "shorter T_step",
    "faster_eef": "faster end effector",
    "no_stop_rate": "not stopping",
    "realworld": "real-world settings",
}


def mean(values):
    """Mean of a non-empty list, summed in order."""
    total = 0.0
    for v in values:
        total += v
    return total / len(values)


def decide(doc):
    """Every claim the runs decide: a list of dicts (id, scope, holds, detail)."""
    cfg = doc["config"]
    runs = doc["runs"]
    out = []

    def pick(**want):
        """Runs whose spec has every field as given."""
        sel = []
        for r in runs:
            s = r["spec"]
            if all(s.get(k) == v for k, v in want.items()):
                sel.append(r)
        return sel

    def all_images(r):
        return r["all_images"]["mean"]

    def vp_images(r):
        return r["viewpoint_images"]["mean"]

    # see_nearest, voxels_nearest: one verdict each over every cell that
    # has both methods; see-nearest's runs are the configuration's.
    main_w = cfg["ig_weighting"]
    for cid, weighting in (("see_nearest", main_w), ("voxels_nearest", "voxels")):
        if cid == "voxels_nearest" and main_w == "voxels":
            continue
        cells = []
        for path in cfg["paths"]:
            for layout in cfg["layouts"]:
                a = pick(experiment="coverage", method="lhvp", layout=layout, path=path,
                         ig_weighting=weighting)
                b = pick(experiment="coverage", method="nearest", layout=layout, path=path,
                         ig_weighting=main_w)
                if a and b:
                    cells.append((layout, path, mean([all_images(r) for r in a]),
                                  mean([all_images(r) for r in b])))
        if cells:
            out.append({
                "id": cid,
                "scope": "every layout and path",
                "holds": all(x > y for _, _, x, y in cells),
                "detail": "; ".join(f"{l}/{p} {100 * x:.1f} vs {100 * y:.1f}"
                                    for l, p, x, y in cells),
            })

    # filter_all, filter_vp: per layout.
    for layout in cfg["layouts"]:
        a = pick(experiment="ablation", method="lhvp", layout=layout)
        b = pick(experiment="ablation", method="lhvp-nofilter", layout=layout)
        if not (a and b):
            continue
        for cid, f in (("filter_all", all_images), ("filter_vp", vp_images)):
            x, y = mean([f(r) for r in a]), mean([f(r) for r in b])
            out.append({
                "id": cid,
                "scope": layout,
                "holds": x > y,
                "detail": f"lhvp {100 * x:.1f} vs lhvp-nofilter {100 * y:.1f}",
            })

    # slower_base, shorter_step, faster_eef: per layout, the sweep's lowest
    # and highest values that have runs, the other two parameters at their
    # defaults; the favoured end within one point of the other or above.
    keys = ("v_base_mps", "t_step_s", "v_eef_mps")
    sweeps = (
        ("slower_base", "v_base_mps", "v_base_sweep", "low", "v_base", "m/s"),
        ("shorter_step", "t_step_s", "t_step_sweep", "low", "T_step", "s"),
        ("faster_eef", "v_eef_mps", "v_eef_sweep", "high", "v_eef", "m/s"),
    )
    for cid, key, sweep, favoured, name, unit in sweeps:
        for layout in cfg["layouts"]:
            have = []
            for v in cfg[sweep]:
                sel = [r for r in pick(experiment="params", layout=layout)
                       if r["spec"][key] == v
                       and all(r["spec"][k] == cfg[k] for k in keys if k != key)]
                if sel:
                    have.append((v, mean([all_images(r) for r in sel])))
            if len(have) < 2:
                continue
            lo = min(have)
            hi = max(have)
            if lo[0] == hi[0]:
                continue
            good, other = (lo, hi) if favoured == "low" else (hi, lo)
            out.append({
                "id": cid,
                "scope": layout,
                "holds": good[1] >= other[1] - 0.01,
                "detail": f"{name} {good[0]} {unit}: {100 * good[1]:.1f}, "
                          f"{other[0]} {unit}: {100 * other[1]:.1f}",
            })

    # no_stop_rate: one verdict over every layout and path with both runs.
    pairs = []
    for layout in cfg["layouts"]:
        for path in cfg["paths"]:
            rates = []
            for stop in (0.0, cfg["stop_s"]):
                sel = pick(experiment="stopping", layout=layout, path=path, stop_s=stop)
                if sel:
                    rates.append(mean([100 * all_images(r) / r["patrol_s"] for r in sel]))
            if len(rates) == 2:
                pairs.append((layout, path, rates[0], rates[1]))
    if pairs:
        out.append({
            "id": "no_stop_rate",
            "scope": "every layout and path",
            "holds": all(x > y for _, _, x, y in pairs),
            "detail": "; ".join(f"{l}/{p} {x:.2f} vs {y:.2f} %/s" for l, p, x, y in pairs),
        })

    # realworld: one verdict over every layout, path and T_step of the
    # real-world experiment with both methods.
    cells = []
    for layout in cfg["layouts"]:
        for path in cfg["paths"]:
            steps = sorted({r["spec"]["t_step_s"]
                            for r in pick(experiment="realworld", layout=layout, path=path)})
            for t in steps:
                a = [r for r in pick(experiment="realworld", method="lhvp", layout=layout,
                                     path=path) if r["spec"]["t_step_s"] == t]
                b = [r for r in pick(experiment="realworld", method="nearest", layout=layout,
                                     path=path) if r["spec"]["t_step_s"] == t]
                if a and b:
                    cells.append((layout, path, t, mean([all_images(r) for r in a]),
                                  mean([all_images(r) for r in b])))
    if cells:
        out.append({
            "id": "realworld",
            "scope": "every layout, path and T_step",
            "holds": all(x > y for _, _, _, x, y in cells),
            "detail": "; ".join(f"{l}/{p} {t} s {100 * x:.1f} vs {100 * y:.1f}"
                                for l, p, t, x, y in cells),
        })
    return out


def sanity(doc):
    """Runs whose viewpoint images cover more than all images (none can)."""
    return [r["spec"] for r in doc["runs"]
            if r["viewpoint_images"]["mean"] > r["all_images"]["mean"]]


def compare(doc, verdicts):
    """Disagreements between the binary's verdicts and these."""
    bad = []
    for c in doc.get("claims", []):
        text = c["claim"]
        for cid, words in BINARY_WORDS.items():
            if words not in text:
                continue
            scope = [v for v in verdicts if v["id"] == cid
                     and (v["scope"].startswith("every") or text.startswith(v["scope"] + ":"))]
            for v in scope:
                if v["holds"] != c["holds"]:
                    bad.append(f"{cid} ({v['scope']}): binary says {c['holds']}, "
                               f"recomputed {v['holds']}")
    return bad


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("results")
    ap.add_argument("--unreproduced", action="append", default=[], choices=IDS,
                    help="a claim reported but not asserted")
    ap.add_argument("--min-claims", type=int, default=1,
                    help="fail when fewer asserted claims than this were decided")
    ap.add_argument("--compare", action="store_true",
                    help="fail when the binary's verdicts differ from these")
    ap.add_argument("--json", action="store_true", help="print the verdicts as JSON")
    a = ap.parse_args(argv)
    try:
        with open(a.results) as f:
            doc = json.load(f)
        verdicts = decide(doc)
        insane = sanity(doc)
    except (OSError, ValueError, KeyError, TypeError, ZeroDivisionError) as e:
        print(f"claims_check: {a.results}: cannot decide the claims: {e!r}", file=sys.stderr)
        return 2
    asserted = [v for v in verdicts if v["id"] not in a.unreproduced]
    failed = [v for v in asserted if not v["holds"]]
    disagree = compare(doc, verdicts) if a.compare else []
    if a.json:
        print(json.dumps({"verdicts": verdicts, "sanity_violations": insane,
                          "disagreements": disagree}, indent=1))
    else:
        for v in verdicts:
            mark = "holds" if v["holds"] else "DOES NOT HOLD"
            note = " (reported, not asserted)" if v["id"] in a.unreproduced else ""
            print(f"{v['id']} [{v['scope']}]: {mark}{note}: {v['detail']}")
        print(f"sanity (not a claim): all images >= viewpoint images in "
              f"{len(doc['runs']) - len(insane)} of {len(doc['runs'])} runs")
        for d in disagree:
            print(f"disagreement: {d}")
    if not asserted:
        print(f"claims_check: {a.results}: no claim to decide", file=sys.stderr)
        return 2
    if len(asserted) < a.min_claims:
        print(f"claims_check: {len(asserted)} claims asserted, fewer than "
              f"--min-claims {a.min_claims}", file=sys.stderr)
        return 1
    for v in failed:
        print(f"claim does not hold: {v['id']} [{v['scope']}]: {v['detail']}", file=sys.stderr)
    for s in insane:
        print(f"sanity check failed: viewpoint images above all images in {s}", file=sys.stderr)
    return 1 if failed or insane or disagree else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
