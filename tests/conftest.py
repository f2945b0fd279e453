"""Shared fixtures: the Furuta plants (devices whose parameters are FurutaParams); the test session in the
pinned numeric environment (furuta_bench.core.numeric_env: the goldens' bits hold on every supported CPU)."""

import os
import pathlib
import shutil

import pytest

from furuta_bench.core import numeric_env  # first: pins OpenBLAS and numpy before anything below loads numpy
from furuta_bench.devices import all_devices
from furuta_bench.devices.furuta.params import FurutaParams

PLANTS = sorted(name for name, device in all_devices().items() if isinstance(device.params, FurutaParams))


def pytest_configure(config):
    """Start the session again in the pinned numeric environment when it began outside it in a way that
    cannot be fixed in-process (a glibc.cpu.hwcaps tunable; numpy loaded before furuta_bench)."""
    if numeric_env.needs_exec():
        capture = config.pluginmanager.getplugin("capturemanager")
        if capture is not None:
            capture.stop_global_capturing()  # the new session writes to the real terminal, not a capture file
        numeric_env.exec_pinned_if_needed()


@pytest.fixture(params=PLANTS)
def plant_name(request):
    return request.param


CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
"""The browser comes from the system's packages (.ci/run installs Debian's chromium), never a download."""


def _browse(page_path, actions):
    """Open ``page_path`` from the disk in headless chromium, run ``actions(page)``; return its result
    and every console error, page error, request that is not a local file, and failed request."""
    from playwright.sync_api import sync_playwright

    problems = []
    with sync_playwright() as playwright:
        browser = playwright.chromium.launch(executable_path=CHROMIUM, args=["--no-sandbox"])
        try:
            page = browser.new_page(viewport={"width": 1200, "height": 800})
            page.on("console", lambda message: problems.append(message.text) if message.type == "error" else None)
            page.on("pageerror", lambda error: problems.append(str(error)))
            page.on("request", lambda request: problems.append(f"network request {request.url}") if not request.url.startswith("file:") else None)
            page.on("requestfailed", lambda request: problems.append(f"failed request {request.url}"))
            page.goto(pathlib.Path(page_path).as_uri())
            page.wait_for_load_state("load")
            result = actions(page)
        finally:
            browser.close()
    return result, problems


@pytest.fixture
def browse():
    """``browse(page_path, actions) -> (actions' result, problems)`` in a real headless chromium: skipped
    with one line where no chromium is installed, except on CI (``.ci/run`` installs it: a failure there)."""
    if not CHROMIUM:
        message = "no chromium on PATH: apt-get install chromium (the results-page tests drive it headless)"
        if os.environ.get("CI") == "true":
            pytest.fail(message)
        pytest.skip(message)
    return _browse


CRASHER = """
import os

def make(context):
    class Crasher:
        def reset(self):
            pass

        def step(self, y, t):
            if context.prior.mp > {threshold!r}:
                os._exit(3)  # the worker process dies mid-episode
            return 0.0

    return Crasher()
"""


@pytest.fixture
def crasher_file(tmp_path):
    """``crasher_file(threshold) -> path`` of a controller file whose worker dies when ``prior.mp > threshold``."""

    def write(threshold: float) -> pathlib.Path:
        path = tmp_path / "crasher.py"
        path.write_text(CRASHER.format(threshold=threshold))
        return path

    return write


@pytest.fixture
def rendering() -> str:
    """The headless GL backend for a test that renders: skipped where none loads, except on CI
    (``.ci/run`` installs the GL libraries, so there a missing one is a failure)."""
    from furuta_bench.outputs.gl import RenderingUnavailable, choose_backend

    try:
        return choose_backend()
    except RenderingUnavailable as error:
        if os.environ.get("CI") == "true":
            raise
        pytest.skip(str(error))
