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

    def __init__(self, root: Path, recording: Path, audio: Path, services=SERVICES, gui_env=None):
        super().__init__(root)
        self.gui_env = gui_env or {}
        self.recording, self.audio, self.services = recording, audio, services
        self.port = free_port()
        self.url = f"http://127.0.0.1:{self.port}/"
        self.database = self.root / "programs.db"

    def __enter__(self) -> GuiCell:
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
        return {"NOCODE_SOURCE__PATH": str(self.recording), "NOCODE_SOURCE__LOOP": "true",
                "NOCODE_SOURCE__REAL_TIME": "true", "NOCODE_CALIBRATION__PROFILES_DIR": str(self.root / "profiles")}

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
    """The tutorial of a mode shows the first time the tab enters it."""
    skip = page.get_by_test_id("tutorial-skip")
    skip.wait_for(timeout=10_000)
    skip.click()
    skip.wait_for(state="hidden")
