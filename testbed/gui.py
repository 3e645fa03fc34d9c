"""The GUI in a cell, driven by a real browser: the services of the suite as processes on their own broker
(the teaching camera on a task's recording, the voice on generated speech behind push-to-talk, the simulated
UR10 and its bridge), the GUI service, and Debian's Chromium through Playwright.

Used by tests/test_gui.py and `make bench-gui`."""

from __future__ import annotations

from pathlib import Path

from shared.broker import free_port
from shared.config import REPO_ROOT
from testbed.harness import ProcessCell, ServiceProcess

CHROMIUM = "/usr/bin/chromium"  # Debian's package; Playwright's own download cannot work on these machines
SCREENSHOTS = REPO_ROOT / "build" / "gui"


class GuiCell(ProcessCell):
    SERVICES = ("fsm", "teaching", "vision", "voice", "sim_robot", "robot_bridge", "gui")

    def __init__(self, root: Path, recording: Path, audio: Path, services=SERVICES, gui_env=None,
                 camera_nice: int | None = None):
        """camera_nice: the teaching camera's scheduling priority instead of its config's (nice -10)."""
        super().__init__(root)
        self.gui_env = gui_env or {}
        self.camera_nice = camera_nice
        self.recording, self.audio, self.services = recording, audio, services
        self.port = free_port()
        self.url = f"http://127.0.0.1:{self.port}/"
        self.database = self.root / "programs.db"

    def __enter__(self) -> GuiCell:
        for _ in range(3):
            try:
                return self._start()
            except RuntimeError as exc:
                # the port found free was taken before the GUI bound it (another test run on this machine):
                # everything was stopped; again on another port
                if "the GUI could not serve" not in str(exc):
                    raise
                self.port = free_port()
                self.url = f"http://127.0.0.1:{self.port}/"
        return self._start()

    def _start(self) -> GuiCell:
        from testbed.loopback import free_controller_host

        host = free_controller_host()
        self.start(self.services, {
            "vision": self.vision_env(),
            "voice": {"NOCODE_AUDIO__KIND": "file", "NOCODE_AUDIO__PATH": str(self.audio),
                      "NOCODE_AUDIO__LOOP": "true", "NOCODE_VAD__PUSH_TO_TALK": "true"},
            "teaching": {"NOCODE_DATABASE": str(self.database)},
            "sim_robot": {"NOCODE_HOST": host},
            "robot_bridge": {"NOCODE_UR__HOST": host},
            "gui": {"NOCODE_PORT": str(self.port), **self.gui_env, "NOCODE_DATABASE": str(self.database),
                    "NOCODE_CODE_DIR": str(self.root / "programs")}})
        return self

    def vision_env(self) -> dict[str, str]:
        env = {"NOCODE_SOURCE__PATH": str(self.recording), "NOCODE_SOURCE__LOOP": "true",
               "NOCODE_SOURCE__REAL_TIME": "true", "NOCODE_CALIBRATION__PROFILES_DIR": str(self.root / "profiles")}
        return env if self.camera_nice is None else {**env, "NOCODE_NICE": str(self.camera_nice)}

    def process(self, name: str) -> ServiceProcess:
        return next(p for p in self.procs if p.name == name)


def launch_chromium(playwright):
    return playwright.chromium.launch(executable_path=CHROMIUM, args=["--no-sandbox", "--disable-gpu"])


def open_page(browser, url: str, width: int = 1280, height: int = 800):
    """A new tab on the operator's page; browser: a Playwright Browser (a fresh context: its own cache and
    login) or a BrowserContext (NiceGUI's scripts from the context's cache: seconds less on a busy machine)."""
    page = browser.new_page()
    page.set_viewport_size({"width": width, "height": height})
    page.goto(url)
    page.get_by_test_id("fsm-state").wait_for()
    return page


def skip_tutorial(page) -> None:
    """The tutorial of a mode shows the first time the tab enters it. The wait is long: with the GUI tests on
    one core, beside the cameras' processes (nice -10), the tutorial came up to 8 s after the click, and CI's
    2 cores once missed 10 s twice in a run."""
    from playwright.sync_api import TimeoutError as PlaywrightTimeout

    skip = page.get_by_test_id("tutorial-skip")
    try:
        skip.wait_for(timeout=30_000)
    except PlaywrightTimeout as exc:  # say what the page showed instead: the state, and what the FSM answered
        heard = page.get_by_test_id("heard").inner_text(timeout=5_000).splitlines()[:6]
        state = page.get_by_test_id("fsm-state").inner_text(timeout=5_000)
        raise AssertionError(f"no tutorial within 30 s; the page shows {state!r}, commands heard {heard}") from exc
    skip.click()
    skip.wait_for(state="hidden")
