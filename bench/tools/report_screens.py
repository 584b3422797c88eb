"""The report in a real browser: checks of the page as Chromium renders it, and
screenshots of its top for the docs.

    python -m mmbench.bench.tools.report_screens --in results/published --out docs/img

writes the report of `--in` into a temporary folder (the results folder is not touched),
opens its `report.html` in headless Chromium at each size of `SIZES`, checks it
(`check_page`: every image loaded, no console error, no horizontal page scroll, every
table-of-contents link lands on an element) and saves `report_top_<width>.png` of the
first screen into `--out`.  Driven by Selenium (the `dev` extra) with Debian's
`chromium` and `chromium-driver` (`apt-get install -y chromium chromium-driver`);
tests/system/test_browser.py runs the same checks.
"""

from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from mmbench.bench.errors import BenchError

if TYPE_CHECKING:
    from selenium.webdriver import Chrome

SIZES = ((1280, 800), (800, 1000))  # (width, height) of the viewport [CSS px]
CHROMIUM = ("chromium", "chromium-browser", "google-chrome")
DRIVER = "chromedriver"
LOAD_TIMEOUT_S = 60


class BrowserUnavailable(BenchError):
    """Selenium, Chromium or its driver is not installed: what to install, in one line."""


@dataclass(frozen=True)
class PageCheck:
    """What the browser saw of the page at one size."""

    width: int
    height: int
    images: int
    broken_images: tuple[str, ...]  # src of each image with no natural size
    console_errors: tuple[str, ...]
    scroll_width: int  # document.scrollingElement.scrollWidth [CSS px]
    inner_width: int
    toc_links: int
    dangling_links: tuple[str, ...]  # TOC hrefs with no element of that id

    @property
    def problems(self) -> list[str]:
        out = [f"image not loaded: {s}" for s in self.broken_images]
        out += [f"console error: {e}" for e in self.console_errors]
        if self.scroll_width > self.inner_width:
            out.append(
                f"page scrolls sideways: scrollWidth {self.scroll_width} > innerWidth "
                f"{self.inner_width}"
            )
        out += [f"table-of-contents link to nothing: {h}" for h in self.dangling_links]
        if not self.toc_links:
            out.append("no table-of-contents links")
        return out


def _binaries() -> tuple[str, str]:
    browser = next((p for p in map(shutil.which, CHROMIUM) if p), None)
    driver = shutil.which(DRIVER)
    if browser is None or driver is None:
        missing = ", ".join(n for n, p in (("chromium", browser), (DRIVER, driver)) if p is None)
        raise BrowserUnavailable(
            f"{missing} not found on PATH; on Debian: apt-get install -y chromium chromium-driver"
        )
    return browser, driver


@contextmanager
def chromium() -> Iterator[Chrome]:
    """A headless Chromium driven by Selenium, with its console log kept."""
    try:
        from selenium import webdriver
        from selenium.webdriver.chrome.service import Service
    except ImportError:
        raise BrowserUnavailable(
            "selenium is not installed; pip install -e '.[dev]' (selenium>=4.15)"
        ) from None
    browser, driver_path = _binaries()
    opts = webdriver.ChromeOptions()
    opts.binary_location = browser
    for arg in (
        "--headless=new",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-dev-shm-usage",
        "--hide-scrollbars",
        "--allow-file-access-from-files",
    ):
        opts.add_argument(arg)
    opts.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    try:
        driver = webdriver.Chrome(options=opts, service=Service(executable_path=driver_path))
    except Exception as exc:  # selenium's own errors: the browser would not start
        raise BrowserUnavailable(f"Chromium did not start: {str(exc).splitlines()[0]}") from None
    try:
        driver.set_page_load_timeout(LOAD_TIMEOUT_S)
        yield driver
    finally:
        driver.quit()


_STATE = """
const imgs = Array.from(document.images);
const toc = Array.from(document.querySelectorAll('nav.toc a[href^="#"]'));
return {
  images: imgs.length,
  broken: imgs.filter(i => !(i.complete && i.naturalWidth > 0 && i.naturalHeight > 0))
              .map(i => i.getAttribute('src')),
  scrollWidth: document.scrollingElement.scrollWidth,
  innerWidth: window.innerWidth,
  toc: toc.length,
  dangling: toc.map(a => a.getAttribute('href'))
               .filter(h => !document.getElementById(decodeURIComponent(h.slice(1)))),
};
"""

_LOADED = "return document.readyState === 'complete' && Array.from(document.images).every(i => i.complete);"


def open_at(driver: Chrome, page: Path, width: int, height: int) -> None:
    """Load `page` in a viewport of width x height CSS px and wait for its images."""
    from selenium.webdriver.support.ui import WebDriverWait

    driver.execute_cdp_cmd(
        "Emulation.setDeviceMetricsOverride",
        {"width": width, "height": height, "deviceScaleFactor": 1, "mobile": False},
    )
    driver.get(page.resolve().as_uri())
    WebDriverWait(driver, LOAD_TIMEOUT_S).until(lambda d: d.execute_script(_LOADED))


def check_page(driver: Chrome, page: Path, width: int, height: int) -> PageCheck:
    """Open `page` at width x height and report what the browser saw."""
    open_at(driver, page, width, height)
    s = driver.execute_script(_STATE)
    logs = driver.get_log("browser")
    errors = tuple(e["message"] for e in logs if e.get("level") == "SEVERE")
    return PageCheck(
        width,
        height,
        int(s["images"]),
        tuple(s["broken"]),
        errors,
        int(s["scrollWidth"]),
        int(s["innerWidth"]),
        int(s["toc"]),
        tuple(s["dangling"]),
    )


def screenshots(
    page: Path, out_dir: Path, sizes: Sequence[tuple[int, int]] = SIZES
) -> tuple[list[Path], list[PageCheck]]:
    """The top screen of `page` at each size, as `out_dir/report_top_<width>.png`, and
    the checks made on the way."""
    out_dir.mkdir(parents=True, exist_ok=True)
    shots, checks = [], []
    with chromium() as driver:
        for w, h in sizes:
            checks.append(check_page(driver, page, w, h))
            driver.execute_script("window.scrollTo(0, 0);")
            path = out_dir / f"report_top_{w}.png"
            driver.save_screenshot(str(path))
            shots.append(path)
    return shots, checks


def main(argv: Sequence[str] | None = None) -> int:
    from mmbench.bench.report.build import build_report
    from mmbench.bench.store.folder import out_folder

    p = argparse.ArgumentParser(
        prog="python -m mmbench.bench.tools.report_screens",
        description="Check the report in headless Chromium and save screenshots of its top.",
    )
    p.add_argument(
        "--in",
        dest="in_dir",
        type=out_folder,
        default="results/published",
        help="results folder (default results/published); it is not written to",
    )
    p.add_argument(
        "--out",
        type=out_folder,
        default="docs/img",
        help="where the screenshots go (default docs/img)",
    )
    args = p.parse_args(argv)
    try:
        with tempfile.TemporaryDirectory() as tmp:
            files = build_report(Path(args.in_dir), Path(tmp))
            shots, checks = screenshots(files.html, Path(args.out))
    except BenchError as exc:
        print(f"report_screens: error: {exc}", file=sys.stderr)
        return 2
    bad = 0
    for c in checks:
        for problem in c.problems:
            print(f"{c.width}x{c.height}: {problem}", file=sys.stderr)
            bad += 1
    for s in shots:
        print(f"wrote {s}")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
