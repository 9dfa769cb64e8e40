"""Write the golden plans of the thesis suite (every method except mvp): the reference that the
package's rearrangements must reproduce (tests/test_golden.py).

    python tests/golden/make_golden.py            # writes tests/golden/thesis_plans.json
    python tests/golden/make_golden.py OUT.json   # elsewhere, to compare by hand
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from ptcot_opt import avoid, scenarios

METHODS = (
    "thesis-position",
    "thesis-position-smooth",
    "thesis-speed",
    "thesis",
    "qp-speed",
    "nlp-heading",
    "nlp-path",
    "scp-path",
)


def golden() -> dict[str, dict[str, object]]:
    out: dict[str, dict[str, object]] = {}
    for enc in scenarios.thesis_suite():
        for method in METHODS:
            plan = avoid(enc, method)
            tr = plan.trajectory
            out[f"{enc.name}|{method}"] = {
                "status": str(plan.status),
                "objective": plan.objective,
                "t": [float(x) if x != float("inf") else "inf" for x in tr.t],
                "p": tr.p.tolist(),
                "v": tr.v.tolist(),
                "a": tr.a.tolist(),
            }
    return out


if __name__ == "__main__":
    path = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(__file__).with_name("thesis_plans.json")
    path.write_text(json.dumps(golden(), separators=(",", ":")))
    print(f"wrote {path}")
