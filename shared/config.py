"""Configuration: config/common.yaml, then config/<service>.yaml, then NOCODE_* environment variables.

Each service has one settings model (a ServiceSettings subclass naming its `service`). Environment variables
override files: NOCODE_CELL=cell2, NOCODE_BUS__PORT=1884, NOCODE_<FIELD> for a service's own field
(nested fields with `__`). NOCODE_CONFIG_DIR points at another config folder.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Annotated, ClassVar, TypeVar

from pydantic import AfterValidator, BaseModel, Field, SecretStr, field_validator
from pydantic_settings import BaseSettings, PydanticBaseSettingsSource, SettingsConfigDict, YamlConfigSettingsSource

from shared.topics import check_segment

REPO_ROOT = Path(__file__).resolve().parent.parent


RepoPath = Annotated[Path, AfterValidator(lambda p: p if p.is_absolute() else REPO_ROOT / p)]
"""A path in configuration: relative ones are taken from the project root, wherever the service runs."""


def config_dir() -> Path:
    return Path(os.environ.get("NOCODE_CONFIG_DIR", REPO_ROOT / "config"))


class ConfigError(RuntimeError):
    """The configuration cannot be used; the message says what and where."""


class BusSettings(BaseModel):
    host: str = "127.0.0.1"
    port: int = Field(18830, ge=1, le=65535)
    ws_port: int = Field(18831, ge=1, le=65535, description="WebSocket listener (browser-side clients).")
    tls: bool = Field(False, description="Connect to tls_port over TLS, verifying the broker with ca_file (a "
                                         "service on another machine than the broker).")
    tls_port: int = Field(18832, ge=1, le=65535, description="The broker's TLS listener.")
    ca_file: RepoPath = Field(REPO_ROOT / "build" / "broker" / "secrets" / "tls" / "ca.crt",
                              description="The certificate authority that signed the broker's certificate.")
    keepalive_s: int = Field(15, ge=5, le=3600)
    reconnect_min_s: int = Field(1, ge=1)
    reconnect_max_s: int = Field(10, ge=1)
    session_expiry_s: int = Field(3600, ge=0, description="How long the broker keeps a service's session.")
    secrets_dir: RepoPath = Field(REPO_ROOT / "build" / "broker" / "secrets",
                              description="Folder of <account>.password files written by broker setup.")
    password: SecretStr | None = Field(None, description="Overrides the password file.")
    max_payload_bytes: int = Field(256 * 1024, ge=1024, description="Larger messages are refused.")
    command_max_age_s: float = Field(2.0, gt=0, le=60, description=(
        "A command (intent, mode or robot command, playback parameters...) stamped longer ago than this is "
        "refused, and the broker drops it undelivered after that many seconds (MQTT 5 message expiry): a "
        "command nobody gave now never moves the cell."))

    def password_for(self, account: str) -> str:
        if self.password is not None:
            return self.password.get_secret_value()
        path = self.secrets_dir / f"{account}.password"
        try:
            return path.read_text().strip()
        except OSError as exc:
            raise ConfigError(f"no broker password for account {account!r}: cannot read {path} ({exc.strerror}); "
                              "run `make broker-setup` or set NOCODE_BUS__PASSWORD") from exc


class ServiceSettings(BaseSettings):
    """Settings every service shares; subclasses add their own fields and set `service`."""

    model_config = SettingsConfigDict(env_prefix="NOCODE_", env_nested_delimiter="__", extra="forbid")
    service: ClassVar[str] = ""

    cell: str = Field("cell1", description="Work cell id: the topic namespace of this installation.")
    bus: BusSettings = Field(default_factory=BusSettings)
    heartbeat_s: float = Field(5.0, gt=0, le=300)
    log_level: str = "INFO"
    nice: int | None = Field(None, ge=-20, le=19, description=(
        "The process's scheduling priority (Unix nice: lower runs first); unset: the one it was started with. "
        "Below that needs CAP_SYS_NICE (docker compose: cap_add SYS_NICE); without it the service runs at "
        "the priority it has and logs why."))

    @field_validator("cell")
    @classmethod
    def _cell_is_segment(cls, v: str) -> str:
        return check_segment(v, "cell")

    @classmethod
    def settings_customise_sources(cls, settings_cls, init_settings, env_settings, dotenv_settings,
                                   file_secret_settings) -> tuple[PydanticBaseSettingsSource, ...]:
        folder = config_dir()
        if not folder.is_dir():
            raise ConfigError(f"config folder {folder} does not exist (NOCODE_CONFIG_DIR)")
        files = [p for p in (folder / "common.yaml", folder / f"{cls.service}.yaml") if p.is_file()]
        yaml_source = YamlConfigSettingsSource(settings_cls, yaml_file=files, deep_merge=True)
        return init_settings, env_settings, yaml_source


S = TypeVar("S", bound=ServiceSettings)


def load_settings(settings_cls: type[S], **overrides) -> S:
    """Build a service's settings, turning every failure into one ConfigError with a readable message."""
    from pydantic import ValidationError
    from yaml import YAMLError

    try:
        return settings_cls(**overrides)
    except ValidationError as exc:
        lines = [f"  {'.'.join(str(p) for p in e['loc'])}: {e['msg']}" for e in exc.errors()]
        raise ConfigError(f"invalid configuration for {settings_cls.service} (files in {config_dir()}, "
                          "NOCODE_* variables):\n" + "\n".join(lines)) from None
    except YAMLError as exc:
        raise ConfigError(f"unreadable YAML in {config_dir()}: {exc}") from None
