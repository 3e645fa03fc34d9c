"""The GUI as a service: the bus feeds the page's model; the page's buttons publish intents (source `gui`),
the talk button and the e-stop. The web server (NiceGUI on uvicorn) runs in its own thread; browsers talk to
it only, never to the broker, so they never see broker credentials."""

from __future__ import annotations

import base64
import logging
import threading
import time

from services.gui import page
from services.gui.config import GuiSettings
from services.gui.model import CellModel, Heard, View
from shared import topics
from shared.bus import Bus
from shared.commands import Command
from shared.config import ConfigError
from shared.messages import (
    CameraFrame,
    EmergencyStop,
    ErrorReport,
    Intent,
    IntentSource,
    PreviewImage,
    TalkButton,
)
from shared.program_store import ProgramStore

log = logging.getLogger(__name__)

COMMAND_KINDS = {c.kind for c in topics.CHANNELS if c.momentary}

# the preview's publisher → the view it fills
VIEWS = {"vision": "teaching", "vision_teleop": "teleop"}


class GuiService:
    def __init__(self, settings: GuiSettings, bus: Bus):
        self.settings, self.bus = settings, bus
        self.model = CellModel(history=settings.history)
        self.password = self._operator_password() if settings.needs_login else None
        self.store = ProgramStore(settings.database)
        m = self.model
        bus.subscribe(topics.FSM_STATE, lambda msg, _t: m.set("fsm", fsm=msg), publisher="fsm")
        bus.subscribe(topics.FSM_RESULT, lambda msg, _t: m.on_result(msg), publisher="fsm")
        bus.subscribe(topics.UTTERANCE, lambda msg, _t: m.on_utterance(msg), publisher="voice")
        bus.subscribe(topics.TEACHING_PROGRESS, lambda msg, _t: m.set("teaching", teaching=msg), publisher="teaching")
        bus.subscribe(topics.PLAYBACK_PROGRESS, lambda msg, _t: m.on_playback(msg), publisher="playback")
        bus.subscribe(topics.ROBOT_STATE, lambda msg, _t: m.on_robot(msg), publisher="robot_bridge")
        bus.subscribe(topics.ROBOT_CONNECTION, lambda msg, _t: m.set("robot", connection=msg),
                      publisher="robot_bridge")
        bus.subscribe(topics.HANDEYE_RESULT, lambda msg, _t: m.set("calibration", handeye=msg), publisher="handeye")
        bus.subscribe(topics.CALIBRATION, lambda msg, _t: m.set("calibration", finger=msg), publisher="vision")
        bus.subscribe(topics.MARKER, lambda msg, _t: m.set("tracking", marker=msg), publisher="vision")
        bus.subscribe(topics.FINGERTIP, self._on_fingertip, publisher="vision")
        bus.subscribe(topics.TELEOP_STATUS, lambda msg, _t: m.set("teleop", teleop=msg), publisher="teleop")
        bus.subscribe(topics.CAMERA, self._on_camera)
        bus.subscribe(topics.PREVIEW, self._on_preview)
        bus.subscribe(topics.ROBOT_CAMERA, self._on_robot_camera, publisher="sim_robot")
        bus.subscribe(topics.STATUS, self._on_status)
        bus.subscribe(topics.ERROR, self._on_error)
        self.server = None
        self.thread: threading.Thread | None = None
        self._tracking_told = 0.0

    def _on_error(self, report: ErrorReport, topic: str) -> None:
        """A refused command (stale, retained, from an account that may not give it) is shown with its
        reason: a command must never fail without a word. Other error reports are the services' own."""
        try:
            _cell, publisher, kind = topics.parse(report.topic)
        except ValueError:
            return
        if kind in COMMAND_KINDS:
            self.model.hear(Heard(at=report.header.stamp, source=f"{report.service} refused",
                                  text=f"{kind.replace('_', ' ')} from {publisher}", outcome="refused",
                                  reason=report.reason))

    def _operator_password(self) -> str:
        try:
            password = self.settings.operator_password_file.read_text().strip()
        except OSError as exc:
            raise ConfigError(f"the GUI binds {self.settings.host}, so it needs the operator login, but "
                              f"{self.settings.operator_password_file} cannot be read ({exc.strerror}): run "
                              "`make setup` (it writes the password) or bind 127.0.0.1") from None
        if len(password) < 12:
            raise ConfigError(f"{self.settings.operator_password_file}: the operator password is shorter than 12 "
                              "characters")
        return password

    # ---- bus → model ------------------------------------------------------------------------------------

    def _on_fingertip(self, pose, _topic: str) -> None:
        """At camera rate; the page is told five times a second, or at once when the tracking state changes."""
        m = self.model
        with m.lock:
            last, m.fingertip = m.fingertip, pose
            now = time.monotonic()
            if last is None or last.tracking is not pose.tracking or now - self._tracking_told >= 0.2:
                self._tracking_told = now
                m.changed("tracking")

    def _on_camera(self, status, topic: str) -> None:
        _cell, service, _kind = topics.parse(topic)
        with self.model.lock:
            self.model.cameras[service] = status  # read by every redraw of the camera captions

    def _on_preview(self, image: PreviewImage, topic: str) -> None:
        _cell, service, _kind = topics.parse(topic)
        name = VIEWS.get(service)
        if name is None:
            return
        self._keep_view(name, View(base64.b64decode(image.jpeg_base64), "image/jpeg", image.captured_at,
                                   time.monotonic(), image.frame_number, image.header.stamp))

    def _on_robot_camera(self, frame: CameraFrame, _topic: str) -> None:
        self._keep_view("robot", View(base64.b64decode(frame.png_base64), "image/png", frame.header.stamp,
                                      time.monotonic()))

    def _keep_view(self, name: str, view: View) -> None:
        with self.model.lock:
            last = self.model.views.get(name)
            view.seq = last.seq + 1 if last else 1
            self.model.views[name] = view
            self.model.changed(f"view:{name}")

    def _on_status(self, status, _topic: str) -> None:
        with self.model.lock:
            self.model.services[status.service] = status
            self.model.changed("services")

    # ---- page → bus -------------------------------------------------------------------------------------

    def intent(self, command: Command, slots: dict | None = None, text: str = "") -> None:
        self.bus.publish(topics.INTENT, Intent(command=command, slots=slots or {}, source=IntentSource.gui,
                                               text=text or command.value.replace("_", " "), given_at=time.time()))

    def talk(self, pressed: bool) -> None:
        self.bus.publish(topics.TALK, TalkButton(pressed=pressed))

    def estop(self) -> None:
        log.warning("e-stop pressed on the GUI")
        self.bus.publish(topics.ESTOP, EmergencyStop(reason="e-stop pressed on the GUI"))

    @property
    def broker_connected(self) -> bool:
        return self.bus.connected

    # ---- the web server -----------------------------------------------------------------------------------

    def start(self) -> None:
        import uvicorn

        app = page.build(self)
        config = uvicorn.Config(app, host=self.settings.host, port=self.settings.port, log_level="warning")
        self.server = uvicorn.Server(config)
        self.thread = threading.Thread(target=self.server.run, daemon=True, name="web")
        self.thread.start()
        deadline = time.monotonic() + 30
        while not self.server.started:
            if not self.thread.is_alive() or time.monotonic() > deadline:
                raise ConfigError(f"the GUI could not serve on {self.settings.host}:{self.settings.port} "
                                  "(is the port in use? set NOCODE_PORT)")
            time.sleep(0.05)
        log.info("GUI on http://%s:%d%s", self.settings.host, self.settings.port,
                 " (operator login)" if self.password else "")

    def stop(self) -> None:
        if self.server is not None:
            self.server.should_exit = True
        if self.thread is not None:
            self.thread.join(timeout=5)
