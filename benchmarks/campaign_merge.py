"""One summary from campaigns that ran different methods over the same encounters.

Usage::

    .venv/bin/python benchmarks/campaign_merge.py DIR_A DIR_B [...] [--first N] --out DIR

Each ``DIR`` holds a ``ptcot bench --out`` campaign (``records.json``, ``summary.json``). The
records of every campaign are pooled, restricted to the encounters that all of them ran (and to
the first ``N`` of those with ``--first``), and summarised again, so that every method's ratios
are taken against the reference methods' plans of the same encounters (the NLPs, run apart,
against ``thesis``). A method that several campaigns ran is taken from the first one given.
``DIR/summary.json`` keeps every campaign's meta under ``sources``.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from ptcot_opt.comparison.campaign import summarise_records
from ptcot_opt.io.jsonutil import to_jsonable


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dirs", nargs="+", type=Path)
    ap.add_argument("--first", type=int, default=None)
    ap.add_argument("--out", type=Path, required=True)
    args = ap.parse_args(argv)
    runs = [json.loads((d / "records.json").read_text()) for d in args.dirs]
    common = set.intersection(*({r["encounter"] for r in recs} for recs in runs))
    order = sorted({(r["encounter_index"], r["encounter"]) for r in runs[0]})
    names = [name for _, name in order if name in common][: args.first]
    keep = set(names)
    records, seen = [], set()
    for recs in runs:  # a method run by several campaigns: the first campaign's records
        own = {r["method"] for r in recs} - seen
        records += [r for r in recs if r["encounter"] in keep and r["method"] in own]
        seen |= own
    sources = [json.loads((d / "summary.json").read_text())["meta"] for d in args.dirs]
    meta = {
        "n_encounters": len(names),
        "methods": list(dict.fromkeys(r["method"] for r in records)),
        "workers": sources[0].get("workers"),
        "wall_time": sum(m.get("wall_time", 0.0) for m in sources),
        "sources": [{"dir": str(d), **m} for d, m in zip(args.dirs, sources, strict=True)],
    }
    args.out.mkdir(parents=True, exist_ok=True)
    doc = {"meta": meta, "methods": summarise_records(records)}
    (args.out / "summary.json").write_text(json.dumps(to_jsonable(doc), indent=1))
    (args.out / "records.json").write_text(json.dumps(to_jsonable(records)))
    print(f"{len(names)} encounters, {len(meta['methods'])} methods -> {args.out}/summary.json")


if __name__ == "__main__":
    main()
