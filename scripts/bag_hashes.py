"""Hash every bag the shipped campaigns give offline: the check that a refactoring changed no byte.

Runs each campaign of config/campaigns (and modes/) of the tree TREE offline into OUT (capped at 30 s,
open loop: ``dut: none``, so the flights are those of any version), and prints one line per bag file:
``<sha256[:16]>  <campaign>/<bag>/<file>``. Diff the output of two trees. The campaign paths are
relative to TREE, so the bags (which store their campaign's path) do not depend on where TREE is.

    python scripts/bag_hashes.py TREE OUT [N]     # N: only the first N campaigns
"""

from __future__ import annotations

import dataclasses
import hashlib
import os
import sys
from pathlib import Path


def main(argv: list[str]) -> int:
    if len(argv) < 2:
        print(__doc__, file=sys.stderr)
        return 2
    tree, out = Path(argv[0]), Path(argv[1]).resolve()
    limit = int(argv[2]) if len(argv) > 2 else None
    os.chdir(tree)
    from hil_campaigns.campaign import load_campaign
    from hil_campaigns.dut_spec import DutSpec
    from hil_campaigns.runner import run_campaign

    root = Path(".")
    camps = sorted(root.glob("config/campaigns/*.yaml")) + sorted(root.glob("config/campaigns/modes/*.yaml"))
    for c in camps[:limit]:
        name = str(c.relative_to("config/campaigns").with_suffix("")).replace("/", "_")
        camp = load_campaign(c)
        camp = dataclasses.replace(camp, duration_s=min(camp.duration_s, 30.0), dut=DutSpec(name="none"))
        run_campaign(camp, out / name, mode="offline", storage="mcap", progress=None)
        for f in sorted(p for p in (out / name).rglob("*") if p.is_file()):
            print(f"{hashlib.sha256(f.read_bytes()).hexdigest()[:16]}  {f.relative_to(out)}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
