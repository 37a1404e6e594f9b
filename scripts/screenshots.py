"""Regenerate the README's pictures: ``docs/demo/`` (the demo's plots and its scene.html, a
screenshot by headless Chromium at 1280×800: Debian's ``chromium``, software WebGL) and
``docs/scenarios/`` (each example scenario's static picture, ``run FILE --picture PNG --hulls``:
the arm at its closest approach to each obstacle and ghosted at each segment's end; and its
errors plot).

    python scripts/screenshots.py            # everything (about a minute per scenario)
    python scripts/screenshots.py --demo     # only docs/demo/
    python scripts/screenshots.py --scenarios  # only docs/scenarios/ (no Chromium needed)
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
FLAGS = [
    "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
    "--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--window-size=1280,800",
    "--virtual-time-budget=10000",
]  # fmt: skip


def screenshot(html: Path, png: Path) -> None:
    """``png`` of ``html`` in headless Chromium (two tries: it now and then stalls), without
    Meshcat's control panel (the page's ``#screenshot``)."""
    exe = shutil.which("chromium") or shutil.which("chromium-browser")
    if exe is None:
        sys.exit("screenshots: Debian's chromium is not installed (apt-get install chromium)")
    for attempt in (1, 2):
        with tempfile.TemporaryDirectory() as profile:
            try:
                subprocess.run([exe, *FLAGS, f"--user-data-dir={profile}",
                                f"--screenshot={png.resolve()}",
                                html.resolve().as_uri() + "#screenshot"],
                               capture_output=True, timeout=180, check=False)  # fmt: skip
                return
            except subprocess.TimeoutExpired:
                if attempt == 2:
                    raise


def demo(tmp: Path) -> None:
    """docs/demo/: the demo's plots and its scene's screenshot."""
    from dq_taskspace.cli import main as cli

    out = tmp / "demo"
    if cli(["demo", "--out", str(out), "--quiet"]) != 0:
        sys.exit(1)
    dest = ROOT / "docs" / "demo"
    dest.mkdir(parents=True, exist_ok=True)
    for name in ("errors.png", "path.png"):
        shutil.copyfile(out / name, dest / name)
    screenshot(out / "scene.html", dest / "scene.png")
    print(f"wrote {dest}/errors.png, path.png, scene.png")


def main() -> int:
    from dq_taskspace.cli import main as cli

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--demo", action="store_true", help="only docs/demo/")
    p.add_argument("--scenarios", action="store_true", help="only docs/scenarios/")
    args = p.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        if not args.scenarios:
            demo(Path(tmp))
        if args.demo:
            return 0
        dest = ROOT / "docs" / "scenarios"
        dest.mkdir(parents=True, exist_ok=True)
        for f in sorted((ROOT / "examples" / "scenarios").glob("*.toml")):
            o = Path(tmp) / f.stem
            png = dest / f"{f.stem}.png"
            if cli(["run", str(f), "--out", str(o), "--quiet", "--no-scene", "--picture",
                    str(png), "--hulls"]) != 0:  # fmt: skip
                return 1
            shutil.copyfile(o / "errors.png", dest / f"{f.stem}_errors.png")
            print(f"wrote {dest}/{f.stem}.png, {f.stem}_errors.png")
    return 0


if __name__ == "__main__":
    sys.exit(main())
