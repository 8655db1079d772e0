"""Fingerprints of every built-in's results, to show a restructuring changed no number.

    python bench/result_hashes.py --save before.json            # record
    python bench/result_hashes.py --compare before.json         # after the change

Each built-in runs in-process (``--backend direct``, and ``--backend batch`` with
``--batch``); every result array is hashed (SHA-256 of its float64 bytes) and its values are
kept, so ``--compare`` reports either "identical" or the largest deviation relative to the
array's largest magnitude.  ``--only NAME ...`` restricts the built-ins.
"""
from __future__ import annotations

import argparse
import hashlib
import json
import sys
from pathlib import Path

import numpy as np

FIELDS = ("w0", "z", "u_rail", "P", "w", "iterations")
#: Fields with one row per contact: a one-wheel run's single row is hashed as the 1-D series
#: it was before results became per wheel, so its hashes compare with older records.
PER_CONTACT = ("w0", "z", "u_rail", "P")


def fingerprint(name: str, backend: str) -> dict[str, dict]:
    import wheelrail

    result = wheelrail.run_scenario(wheelrail.builtin(name), backend=backend).result
    out = {}
    for field in FIELDS:
        a = np.ascontiguousarray(np.asarray(getattr(result, field), dtype=float))
        if field in PER_CONTACT and a.shape[0] == 1:
            a = a[0]  # one wheel: the row, hashed and shaped as before results were per wheel
        out[field] = {"sha256": hashlib.sha256(a.tobytes()).hexdigest(), "shape": list(a.shape),
                      "values": a.ravel().tolist()}
    return out


def compare(old: dict, new: dict) -> list[str]:
    lines = []
    for key in sorted(set(old) | set(new)):
        if key not in old or key not in new:
            lines.append(f"{key}: only in {'new' if key in new else 'old'}")
            continue
        worst = []
        for field in FIELDS:
            a, b = old[key][field], new[key][field]
            if a["sha256"] == b["sha256"]:
                continue
            x, y = np.asarray(a["values"]), np.asarray(b["values"])
            if x.shape != y.shape:
                worst.append(f"{field} shape {a['shape']} -> {b['shape']}")
                continue
            scale = max(float(np.max(np.abs(x))), 1e-300)
            worst.append(f"{field} {float(np.max(np.abs(x - y))) / scale:.2e}")
        lines.append(f"{key}: " + ("identical" if not worst else "differs: " + ", ".join(worst)))
    return lines


def main(argv: list[str] | None = None) -> int:
    from wheelrail.io.scenario_files import builtin_names

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--save", type=Path)
    ap.add_argument("--compare", type=Path)
    ap.add_argument("--only", nargs="*")
    ap.add_argument("--batch", action="store_true", help="also the batch backend (single-contact built-ins)")
    args = ap.parse_args(argv)
    names = args.only or builtin_names()
    results = {}
    for name in names:
        results[f"{name}/direct"] = fingerprint(name, "direct")
        if args.batch:
            try:
                results[f"{name}/batch"] = fingerprint(name, "batch")
            except Exception as exc:  # not every built-in is batchable
                print(f"{name}/batch: skipped ({type(exc).__name__}: {exc})", file=sys.stderr)
        print(f"{name}: done", file=sys.stderr)
    if args.save:
        args.save.write_text(json.dumps(results))
    if args.compare:
        old = json.loads(args.compare.read_text())
        if args.only:
            old = {k: v for k, v in old.items() if k.split("/")[0] in names}
        lines = compare(old, results)
        print("\n".join(lines))
        return 0 if all(line.endswith("identical") for line in lines) else 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
