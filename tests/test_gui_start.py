"""The GUI service starting, without a browser or a cell: refused beyond loopback without the operator's
password file, and a test cell's GUI moved to another port when the one found free is taken first. Apart
from tests/test_gui.py (one cell for the file, run with the heavy files): these start only the GUI."""

from __future__ import annotations

import socket
import urllib.request

from testbed.gui import GuiCell
from testbed.harness import ServiceProcess


def test_without_its_password_file_a_gui_beyond_loopback_does_not_start(broker, tmp_path):
    gui = ServiceProcess("gui", broker.files, env={
        "NOCODE_HOST": "0.0.0.0", "NOCODE_OPERATOR_PASSWORD_FILE": str(tmp_path / "missing")}).start()
    assert gui.process.wait(30) == 2
    assert "needs the operator login" in gui.output()


def test_a_gui_cell_moves_to_another_port_when_its_port_is_taken_before_the_gui_binds_it(tmp_path):
    """Two test runs on one machine: the port found free may be taken before the GUI serves on it."""
    cell = GuiCell(tmp_path / "cell", tmp_path / "unused.db3", tmp_path / "unused", services=("gui",))
    chosen = cell.port
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", chosen))
        taken.listen()
        with cell:
            assert cell.port != chosen
            with urllib.request.urlopen(cell.url, timeout=30) as page:
                assert page.status == 200
    log = (tmp_path / "cell" / "broker" / "gui-cell1.log").read_text()
    assert f"the GUI could not serve on 127.0.0.1:{chosen}" in log, log
