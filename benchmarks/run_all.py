"""Run every benchmark in one go and assemble ``benchmarks/RESULTS.md``.

Each ``bench_*.py`` script writes its own section (``RESULTS_<name>.md``) with the machine,
versions and load average of its run; this script runs them one after another in the same
interpreter environment (the ``bench`` extra: ``pip install -e '.[bench]'``) and concatenates
the sections under one header, so ``RESULTS.md`` always holds the latest complete table.

    python benchmarks/run_all.py                 # all benchmarks, then RESULTS.md
    python benchmarks/run_all.py --only dmp rhythmic
    python benchmarks/run_all.py --assemble      # only re-assemble from existing sections
"""

from __future__ import annotations

import argparse
import datetime as _dt
import platform
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
ORDER = ["dmp", "rhythmic", "database", "recognition", "agents", "limits", "promp",
         "learning", "fleet", "runtime"]


def sections() -> list[tuple[str, Path]]:
    """Existing ``(name, section file)`` pairs in report order."""
    found = {p.stem.removeprefix("RESULTS_"): p for p in HERE.glob("RESULTS_*.md")}
    names = [n for n in ORDER if n in found] + sorted(set(found) - set(ORDER))
    return [(n, found[n]) for n in names]


def run(names: list[str]) -> int:
    """Run ``bench_<name>.py`` for each name; return the number of failures."""
    failures = 0
    for name in names:
        script = HERE / f"bench_{name}.py"
        if not script.exists():
            print(f"skip {name}: {script.name} not found", file=sys.stderr)
            continue
        print(f"== {script.name}", file=sys.stderr, flush=True)
        code = subprocess.call([sys.executable, str(script)])
        if code != 0:
            print(f"   {script.name} failed with exit code {code}", file=sys.stderr)
            failures += 1
    return failures


def _nest(text: str) -> str:
    """Shift the section's headings so its top level becomes ``##``."""
    lines = text.splitlines()
    levels = [len(ln) - len(ln.lstrip("#")) for ln in lines if ln.startswith("#")]
    shift = 2 - min(levels) if levels else 0
    if shift <= 0:
        return text
    return "\n".join("#" * shift + ln if ln.startswith("#") else ln for ln in lines)


def assemble() -> Path:
    """Write RESULTS.md from the section files."""
    now = _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    parts = [
        "# motorbase benchmark results\n",
        f"Assembled {now} on {platform.machine()} with Python {platform.python_version()} by "
        "`python benchmarks/run_all.py`. Each section below is the latest run of one "
        "`bench_*.py` script and states its own machine, versions and load. Speeds are "
        "ratios measured side by side with the peer libraries in the same run.\n",
    ]
    for name, path in sections():
        parts.append(f"<!-- from {path.name} -->\n{_nest(path.read_text().strip())}\n")
    out = HERE / "RESULTS.md"
    out.write_text("\n".join(parts))
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", nargs="+", choices=ORDER, help="benchmarks to run")
    parser.add_argument("--assemble", action="store_true", help="do not run, only assemble")
    args = parser.parse_args(argv)
    failures = 0 if args.assemble else run(args.only or ORDER)
    print(f"wrote {assemble()}", file=sys.stderr)
    return 1 if failures else 0


if __name__ == "__main__":
    raise SystemExit(main())
