"""The report as a reader sees it: generated from the committed results into a tmp
folder and opened in headless Chromium (Selenium) at 1280 x 800 and 800 x 1000.

Every image loads with a non-zero natural size, the console has no error, the page
never scrolls sideways (wide tables scroll in their own box), and every link of the
table of contents lands on an element.  Run alone with `python -m pytest -m browser`.
Skipped, saying why, only where Chromium, its driver or Selenium is not installed
(`.ci/run` installs them: `apt-get install -y chromium chromium-driver`)."""

from __future__ import annotations

from pathlib import Path

import pytest

from mmbench.bench.report import build as report
from mmbench.bench.tools import report_screens

ROOT = Path(__file__).resolve().parents[2]
PUBLISHED = ROOT / "results" / "published"
CAMPAIGN = ROOT / "results" / "campaign"

pytestmark = pytest.mark.browser


@pytest.fixture(scope="module")
def driver():
    try:
        with report_screens.chromium() as d:
            yield d
    except report_screens.BrowserUnavailable as exc:
        pytest.skip(f"no browser to test the report in: {exc}")


@pytest.fixture(scope="module", params=[PUBLISHED, CAMPAIGN], ids=["published", "campaign"])
def page(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp(request.param.name)
    return report.build_report(request.param, out).html


@pytest.mark.parametrize(("width", "height"), report_screens.SIZES)
def test_report_renders_cleanly(driver, page: Path, width: int, height: int) -> None:
    check = report_screens.check_page(driver, page, width, height)
    assert check.inner_width == width
    assert check.images > 0 and check.toc_links > 3
    assert check.problems == [], "\n".join(check.problems)


def test_the_check_catches_a_broken_page(driver, tmp_path: Path) -> None:
    """A page that does all four wrongs is caught four times over."""
    bad = tmp_path / "bad.html"
    bad.write_text(
        '<!DOCTYPE html><html><head><meta name="viewport" content="width=device-width">'
        '</head><body><nav class="toc"><a href="#nowhere">x</a></nav>'
        '<img src="missing.png"><table style="width:3000px"><tr><td>wide</td></tr></table>'
        "<script>console.error('boom')</script></body></html>"
    )
    check = report_screens.check_page(driver, bad, 800, 1000)
    text = "\n".join(check.problems)
    assert "missing.png" in text and "boom" in text
    assert "scrolls sideways" in text and "#nowhere" in text


def test_screenshots_command(tmp_path: Path, driver) -> None:
    assert report_screens.main(["--in", str(PUBLISHED), "--out", str(tmp_path)]) == 0
    for w, _ in report_screens.SIZES:
        data = (tmp_path / f"report_top_{w}.png").read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 20_000


def test_screenshots_command_bad_input_is_one_line(tmp_path: Path, capsys) -> None:
    assert report_screens.main(["--in", str(tmp_path / "nowhere"), "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("report_screens: error:") and "\n" not in err and "nowhere" in err
