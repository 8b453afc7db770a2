"""`aliquot preflight`: what is missing before the real cell may move (exit 1 when anything FAILs)."""
from __future__ import annotations

import json
from pathlib import Path


def register(sub) -> None:
    p = sub.add_parser("preflight", help="check zones, layout, register map, serial device and AUBO link "
                                         "before running on real hardware")
    p.add_argument("--config", type=Path, default=None, help="config directory (default: the checkout's config/)")
    p.add_argument("--hardware", type=Path, default=None,
                   help="hardware overlay directory (default: <config>/hardware)")
    p.add_argument("--json", action="store_true", help="print the checks as JSON")
    p.set_defaults(func=run)


def run(args) -> int:
    from aliquot_planner import preflight
    from aliquot_planner.config import repo_root

    cfg = (args.config or repo_root() / "config").resolve()
    hw = (args.hardware or cfg / "hardware").resolve()
    checks = preflight.run(cfg, hw)
    rep = preflight.report(checks)
    if args.json:
        print(json.dumps(rep, indent=2))
    else:
        for c in checks:
            print(c.line())
        fails = sum(c.level == preflight.FAIL for c in checks)
        print(f"\n{'READY' if rep['ready'] else 'NOT READY'}: {len(checks)} checks, {fails} failed "
              f"(config {cfg}, hardware {hw})")
    return 0 if rep["ready"] else 1
