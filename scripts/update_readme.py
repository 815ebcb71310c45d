"""Regenerate the README's generated sections from the commands that produce them.

Run: python scripts/update_readme.py [--skip-bench]

* ``lagmpc reproduce --out docs/reproduce`` -> Table 3 section and figures
* ``lagmpc report --out docs/report`` -> the tracking report beyond the paper
* ``lagmpc bench --json`` -> docs/bench/bench.json, the performance section and its plot
"""

from __future__ import annotations

import argparse
import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
README = ROOT / "README.md"


def splice(text: str, name: str, body: str) -> str:
    pat = re.compile(rf"(<!-- {name}:start -->\n).*?(<!-- {name}:end -->)", re.S)
    if not pat.search(text):
        raise SystemExit(f"README has no <!-- {name}:start/end --> markers")
    return pat.sub(lambda m: m.group(1) + body.rstrip() + "\n" + m.group(2), text)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--skip-bench", action="store_true")
    ap.add_argument("--reuse-bench", action="store_true",
                    help="render docs/bench/bench.json (an earlier 'lagmpc bench --json') again")
    args = ap.parse_args()
    out = ROOT / "docs" / "reproduce"
    subprocess.run([sys.executable, "-m", "lagmpc", "reproduce", "--out", str(out), "-q"],
                   check=True, stdout=subprocess.DEVNULL)
    text = README.read_text()
    text = splice(text, "table3", (out / "table3.md").read_text())
    rep = ROOT / "docs" / "report"
    subprocess.run([sys.executable, "-m", "lagmpc", "report", "--out", str(rep), "-q"],
                   check=True, stdout=subprocess.DEVNULL)
    text = splice(text, "report", (rep / "report.md").read_text())
    if not args.skip_bench:
        import json

        sys.path.insert(0, str(ROOT / "benchmarks"))
        from bench import bench_markdown, plot_scaling

        bdir = ROOT / "docs" / "bench"
        bdir.mkdir(parents=True, exist_ok=True)
        if args.reuse_bench:
            data = json.loads((bdir / "bench.json").read_text())
        else:
            raw = subprocess.run([sys.executable, "-m", "lagmpc", "bench", "--json"],
                                 check=True, capture_output=True, text=True).stdout
            data = json.loads(raw)
        (bdir / "bench.json").write_text(json.dumps(data, indent=2) + "\n")
        (bdir / "bench.md").write_text(bench_markdown(data))
        fig = plot_scaling(data)
        fig.savefig(bdir / "scaling.png", dpi=110)
        text = splice(text, "bench", bench_markdown(data))
    README.write_text(text)
    print("README updated")


if __name__ == "__main__":
    main()
