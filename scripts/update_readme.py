"""Regenerate the README's generated sections from the commands that produce them.

Run: python scripts/update_readme.py [--skip-bench]

* ``lagmpc reproduce --out docs/reproduce`` -> Table 3 section and figures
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
    ap.parse_args()
    out = ROOT / "docs" / "reproduce"
    subprocess.run([sys.executable, "-m", "lagmpc", "reproduce", "--out", str(out), "-q"],
                   check=True, stdout=subprocess.DEVNULL)
    text = README.read_text()
    text = splice(text, "table3", (out / "table3.md").read_text())
    README.write_text(text)
    print("README updated")


if __name__ == "__main__":
    main()
