"""docker-compose.yml, the Dockerfile and the Procfiles name real entry points and agree with each other."""

import importlib.util
import re
import shutil
import subprocess

import pytest
import yaml

from shared.config import REPO_ROOT

COMPOSE = REPO_ROOT / "docker-compose.yml"


def compose_config(*args: str) -> str:
    exe = shutil.which("docker-compose")
    if exe is None:
        pytest.skip("docker-compose (Debian package) is not installed: run `make setup`")
    done = subprocess.run([exe, "-f", str(COMPOSE), *args], cwd=REPO_ROOT, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    return done.stdout


def module_of(command: list[str] | str) -> str:
    words = command.split() if isinstance(command, str) else command
    assert words[:2] == ["python", "-m"], f"service command should be `python -m <module>`: {command}"
    return words[2]


def is_entry_point(module: str) -> bool:
    spec = importlib.util.find_spec(module)
    return spec is not None and (spec.submodule_search_locations is None
                                 or importlib.util.find_spec(module + ".__main__") is not None)


def test_compose_file_is_valid():
    compose_config("config", "-q")
    assert compose_config("--profile", "sim", "config", "--services").split() == ["broker", "fsm", "demo"]


def test_every_compose_command_is_a_real_entry_point_with_an_account():
    resolved = yaml.safe_load(compose_config("--profile", "sim", "config"))
    for name, service in resolved["services"].items():
        if name == "broker":
            assert service["image"].startswith("eclipse-mosquitto:2")
            continue
        module = module_of(service["command"])
        assert is_entry_point(module), f"{name}: {module} has no entry point"
        assert service["build"]["dockerfile"] == "docker/service.Dockerfile"
        for secret in service["secrets"]:
            assert secret["target"].endswith(".password")


def test_procfiles_start_real_modules_and_cover_compose():
    compose_services = set(yaml.safe_load(COMPOSE.read_text())["services"])
    for procfile in ("Procfile", "Procfile.demo"):
        entries = dict(line.split(":", 1) for line in (REPO_ROOT / procfile).read_text().splitlines()
                       if line and not line.startswith("#"))
        for name, command in entries.items():
            assert is_entry_point(module_of(command.strip())), f"{procfile}: {name}"
        assert set(entries) <= compose_services, f"{procfile} runs something docker-compose.yml lacks"
    assert compose_services - {"demo"} <= set(dict(
        line.split(":", 1) for line in (REPO_ROOT / "Procfile").read_text().splitlines()
        if line and not line.startswith("#"))), "a compose service is missing from the Procfile"


def test_dockerfile_copies_what_services_import():
    dockerfile = (REPO_ROOT / "docker" / "service.Dockerfile").read_text()
    copied = set(re.findall(r"^COPY (\S+)", dockerfile, re.M))
    assert {"shared", "services", "config"} <= copied


def test_broker_config_renders_for_docker(broker):
    conf = (broker.files.root / "docker" / "mosquitto.conf").read_text()
    assert "listener 1883" in conf and "listener 9001" in conf and "allow_anonymous false" in conf
    assert "@" not in "".join(l for l in conf.splitlines() if not l.startswith("#"))
