"""Headless Chromium (Debian's ``chromium``): a page's screenshot, its title once its scene is drawn (the pages of
:mod:`pipeline.viewer.html` set it), and the console errors it logged. WebGL runs on SwiftShader (no GPU)."""

from __future__ import annotations

import html
import shutil
import subprocess
import tempfile
from pathlib import Path

import numpy as np

FLAGS = ["--headless=new", "--no-sandbox", "--disable-gpu", "--enable-unsafe-swiftshader", "--use-angle=swiftshader",
         "--timeout=8000", "--enable-logging=stderr", "--v=0"]


def chromium() -> str | None:
    """The browser's path, or None if there is none (``apt-get install chromium``)."""
    for name in ("chromium", "chromium-browser", "google-chrome"):
        path = shutil.which(name)
        if path:
            return path
    return None


def render(page: Path, screenshot: Path, size: tuple[int, int] = (900, 650)) -> tuple[np.ndarray, str, list[str]]:
    """Write ``screenshot`` (PNG, ``size`` pixels) of ``page``; returns (its RGB image (h, w, 3) floats in [0, 1],
    the page's title after it was built, uncaught-exception lines of the console). The pages count their own
    ``console.error`` calls and errors in their title (``console_errors=N``). ``ValueError`` in one line without
    Chromium, when it fails or writes no PNG."""
    screenshot = Path(screenshot)
    screenshot.parent.mkdir(parents=True, exist_ok=True)
    import matplotlib.image

    browser = chromium()
    if browser is None:
        raise ValueError("no Chromium on this machine for the screenshot (apt-get install chromium)")
    if screenshot.is_dir():
        raise ValueError(f"{screenshot}: is a folder, not a PNG file to write")
    url = page.resolve().as_uri()
    screenshot.unlink(missing_ok=True)  # a PNG left from an earlier run must not pass for this one
    try:
        with tempfile.TemporaryDirectory() as profile:  # its own profile: no hand-over to another running Chromium
            flags = [*FLAGS, f"--user-data-dir={profile}"]
            shot = subprocess.run([browser, *flags, f"--window-size={size[0]},{size[1]}",
                                   f"--screenshot={screenshot}", url], capture_output=True, text=True, timeout=180)
            dom = subprocess.run([browser, *flags, "--dump-dom", url], capture_output=True, text=True, timeout=180)
    except (OSError, subprocess.TimeoutExpired) as exc:
        raise ValueError(f"Chromium failed on {page}: {exc}") from None
    if shot.returncode != 0 or not screenshot.is_file():
        raise ValueError(f"Chromium wrote no screenshot of {page} (exit code {shot.returncode})")
    title = html.unescape(dom.stdout.split("<title>", 1)[-1].split("</title>", 1)[0]) if "<title>" in dom.stdout else ""
    errors = [line for line in (shot.stderr + dom.stderr).splitlines() if "CONSOLE" in line and "Uncaught" in line]
    return matplotlib.image.imread(screenshot)[..., :3], title, errors


def main(argv: list[str] | None = None) -> int:
    """``python -m pipeline.viewer.browser PAGE.html OUT.png [WIDTH HEIGHT]``: a screenshot of a page."""
    import sys

    args = sys.argv[1:] if argv is None else argv
    if len(args) not in (2, 4):
        print("usage: python -m pipeline.viewer.browser PAGE.html OUT.png [WIDTH HEIGHT]", file=sys.stderr)
        return 2
    try:
        size = (int(args[2]), int(args[3])) if len(args) == 4 else (900, 800)
        if not Path(args[0]).is_file():
            raise ValueError(f"{args[0]}: no such page")
        _, title, errors = render(Path(args[0]), Path(args[1]), size)
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(f"{title}: wrote {args[1]}" + (f" ({len(errors)} console errors)" if errors else ""))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
