"""Real-browser tests: headless Chromium draws the Meshcat scene, recorded and live.

Both of the ways users look at a run are screenshot in headless Chromium (software WebGL
through SwiftShader, no GPU, no network) and the PNG is checked for the RX90B itself: its
yellow paint (rgba 0.96 0.76 0.05, about RGB 245 194 13 before lighting) must cover a
visible part of the image. A blank page, a WebGL error text, a scene that never arrived or
an empty grid all fail. Chromium is Debian's ``chromium`` (``scripts/install_chromium.sh``,
which ``make test`` runs first); without it these tests fail, they never skip.
"""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import tempfile
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pytest
from matplotlib.image import imread
from pydrake.geometry import StartMeshcat

from ns_drake.config import load_scenario
from ns_drake.station.station import make_station

pytestmark = pytest.mark.browser  # needs Chromium: `pytest -m 'not browser'` skips

REPO = Path(__file__).resolve().parents[1]
CHROMIUM = Path(os.environ.get("NS_DRAKE_CHROMIUM", "/usr/bin/chromium"))
WINDOW = (1280, 960)
CHROMIUM_FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--enable-unsafe-swiftshader",  # Software WebGL: three.js renders without a GPU.
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    "--disable-quic",
    f"--window-size={WINDOW[0]},{WINDOW[1]}",
]
# The live page receives its scene over a websocket after it has loaded, so Chromium gets
# a virtual-time budget to let that arrive (the page is done in ~3 s of real time). The
# replay builds its scene in inline scripts before its load event, where Chromium takes the
# screenshot anyway; with a budget the replay's animation made Chromium take 10-15 s and
# hang in 2 of 6 tries here, so the replay gets none.
LIVE_FLAGS = ["--virtual-time-budget=10000"]
# No host name resolves: the replay must draw from its own bytes, as it would offline.
OFFLINE_FLAGS = ["--host-resolver-rules=MAP * ~NOTFOUND"]
CHROMIUM_TIMEOUT_S = 60.0
# The arm covers ~3 % of the window through the station's camera on the work area (~0.6 %
# in Meshcat's default view, far off); both pass, a page without the arm has ~0.015 %.
MIN_YELLOW_FRACTION = 0.003
# An empty scene still has ~0.015 % yellow: the world triad's x axis on the floor.
MAX_YELLOW_FRACTION_EMPTY = 0.001


def require_chromium() -> Path:
    """Fails (never skips) the calling test when Chromium is not installed."""
    if not (CHROMIUM.is_file() and os.access(CHROMIUM, os.X_OK)):
        pytest.fail(
            f"{CHROMIUM} not found: run `scripts/install_chromium.sh` as root (`make test` "
            "runs it; it installs Debian's chromium), or set NS_DRAKE_CHROMIUM to a "
            "Chromium binary",
            pytrace=False,
        )
    return CHROMIUM


def screenshot(url: str, png: Path, extra_flags: Sequence[str] = ()) -> np.ndarray:
    """Screenshots ``url`` in a fresh headless Chromium profile; returns RGB in [0, 255].

    A Chromium that hangs is killed with all its child processes after
    CHROMIUM_TIMEOUT_S and tried once more (a hang is Chromium's, a wrong picture is ours:
    the retry cannot turn a bad render into a pass).
    """
    chromium = require_chromium()
    for attempt in (1, 2):
        png.unlink(missing_ok=True)
        with tempfile.TemporaryDirectory(prefix="chromium-", ignore_cleanup_errors=True) as d:
            cmd = [
                str(chromium),
                *CHROMIUM_FLAGS,
                f"--user-data-dir={d}",
                *extra_flags,
                f"--screenshot={png}",
                url,
            ]
            # HOME too: Debian's wrapper and the crash reporter write below $HOME/.config.
            env = {**os.environ, "HOME": d}
            proc = subprocess.Popen(
                cmd,
                stdout=subprocess.PIPE,
                stderr=subprocess.PIPE,
                text=True,
                env=env,
                start_new_session=True,  # Own process group: a hang is killed entirely.
            )
            try:
                out, err = proc.communicate(timeout=CHROMIUM_TIMEOUT_S)
                break
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()
                proc.stdout.close()
                proc.stderr.close()
                if attempt == 2:
                    pytest.fail(f"Chromium hung twice (> {CHROMIUM_TIMEOUT_S:g} s) on {url}")
    tail = "\n".join((out + err).strip().splitlines()[-5:])
    assert proc.returncode == 0 and png.is_file(), f"Chromium failed on {url}:\n{tail}"
    image = imread(png)  # PNG -> float32 in [0, 1], (H, W, 3 or 4).
    assert image.shape[:2] == (WINDOW[1], WINDOW[0]), image.shape
    return image[..., :3].astype(np.float64) * 255.0


def yellow_fraction(rgb: np.ndarray) -> float:
    """Fraction of pixels in the arm's lit yellow: R > 150, G > 100, B < 90, R > G > B."""
    r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
    return float(np.mean((r > 150) & (g > 100) & (b < 90) & (r > g) & (g > b)))


def assert_drawn(rgb: np.ndarray, png: Path) -> None:
    """The page is not one flat colour (a blank page or an undrawn canvas)."""
    colours = np.unique(rgb.reshape(-1, 3).round(), axis=0)
    assert rgb.std() > 5.0 and len(colours) > 100, (
        f"{png}: blank page (std {rgb.std():.1f}, {len(colours)} colours)"
    )


def assert_arm_visible(rgb: np.ndarray, png: Path) -> None:
    """The RX90B's yellow covers at least MIN_YELLOW_FRACTION of the screenshot."""
    assert_drawn(rgb, png)
    fraction = yellow_fraction(rgb)
    assert fraction > MIN_YELLOW_FRACTION, (
        f"{png}: {100 * fraction:.3f} % arm-yellow pixels, expected > "
        f"{100 * MIN_YELLOW_FRACTION:.1f} %: the robot was not drawn"
    )


@pytest.fixture(scope="module")
def replay(tmp_path_factory) -> Path:
    """A 1.5 s contact_logo run recorded by the command line users type (one per module)."""
    out = tmp_path_factory.mktemp("contact_logo")
    html = out / "replay.html"
    args = ["--duration", "1.5", "--record", str(html), "--out", str(out), "--no-progress"]
    proc = subprocess.run(
        [sys.executable, str(REPO / "diagrams" / "contact_logo.py"), *args],
        capture_output=True,
        text=True,
        cwd=out,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    return html


def test_recorded_replay_is_self_contained(replay):
    """`--record` wrote one HTML page that loads no script or stylesheet from elsewhere."""
    text = replay.read_text()
    assert len(text) > 1_000_000, "the replay should embed three.js and the meshes"
    assert not re.search(r"<script[^>]*\ssrc\s*=", text), "replay loads an external script"
    assert not re.search(r"<link[^>]*\shref\s*=\s*[\"']https?:", text), "external stylesheet"
    assert (replay.parent / "metrics.json").is_file()


def test_recorded_replay_renders_the_arm(replay):
    """The HTML replay, opened from disk with no name resolving, draws the yellow RX90B."""
    png = replay.with_name("replay.png")
    rgb = screenshot(replay.as_uri(), png, OFFLINE_FLAGS)
    assert_arm_visible(rgb, png)


def test_live_meshcat_page_renders_the_arm(tmp_path):
    """The live Meshcat page shows the station once it is published, and not before.

    The same page with an empty scene is the control: its background, grid and controls
    must not pass for the arm, so the yellow that appears afterwards is the station's.
    """
    require_chromium()
    meshcat = StartMeshcat()
    empty_png = tmp_path / "live_empty.png"
    empty = screenshot(meshcat.web_url(), empty_png, LIVE_FLAGS)
    assert_drawn(empty, empty_png)
    assert yellow_fraction(empty) < MAX_YELLOW_FRACTION_EMPTY, (
        f"{empty_png}: {100 * yellow_fraction(empty):.3f} % yellow without a robot"
    )

    station = make_station(load_scenario("contact_logo"), meshcat)
    context = station.CreateDefaultContext()
    station.set_initial_state(context)
    station.ForcedPublish(context)
    png = tmp_path / "live.png"
    rgb = screenshot(meshcat.web_url(), png, LIVE_FLAGS)
    assert_arm_visible(rgb, png)
