"""`atconsole serve` refuses to expose real devices without the auth token."""

from __future__ import annotations

import logging

import pytest

from server.cli.main import main
from server.core.exposure import ServeRefusedError, check_exposure, is_loopback, real_drivers
from server.core.settings import Settings

MOTOROS = '{"type": "motoros", "host": "192.168.255.1"}'


def test_loopback_addresses() -> None:
    assert all(is_loopback(h) for h in ("127.0.0.1", "127.1.2.3", "::1", "localhost", "[::1]"))
    assert not any(is_loopback(h) for h in ("0.0.0.0", "::", "192.168.1.5", "console.lab"))


def test_real_devices_are_named_by_their_setting(tmp_path) -> None:
    settings = Settings(data_dir=tmp_path, arm_driver=MOTOROS, camera_driver="opencv")
    assert real_drivers(settings) == ["ATCONSOLE_ARM_DRIVER (motoros)",
                                      "ATCONSOLE_CAMERA_DRIVER (opencv)"]  # fmt: skip
    assert real_drivers(Settings(data_dir=tmp_path, camera_driver="demo")) == []


def test_exposed_real_devices_need_the_token(tmp_path) -> None:
    exposed = Settings(data_dir=tmp_path, host="0.0.0.0", hand_driver='{"type": "modbus", '
                       '"port": "/dev/ttyUSB0"}')  # fmt: skip
    with pytest.raises(ServeRefusedError, match="ATCONSOLE_AUTH_TOKEN") as info:
        check_exposure(exposed)
    assert "ATCONSOLE_HAND_DRIVER (modbus)" in str(info.value)
    assert "ATCONSOLE_HOST=127.0.0.1" in str(info.value)
    long_token = "s3cret-0123456789"
    assert check_exposure(exposed.model_copy(update={"auth_token": long_token})) is None
    assert check_exposure(exposed, host="127.0.0.1") is None


def test_exposed_simulated_devices_get_the_token_hint(tmp_path) -> None:
    warning = check_exposure(Settings(data_dir=tmp_path, host="0.0.0.0"))
    assert warning is not None and "docker run -e ATCONSOLE_AUTH_TOKEN" in warning


def test_serve_exits_before_binding(tmp_path, monkeypatch, caplog) -> None:
    monkeypatch.setenv("ATCONSOLE_ARM_DRIVER", MOTOROS)
    monkeypatch.delenv("ATCONSOLE_AUTH_TOKEN", raising=False)

    def never(*args, **kwargs) -> None:
        raise AssertionError("uvicorn must not start")

    monkeypatch.setattr("uvicorn.run", never)
    with caplog.at_level(logging.ERROR):
        code = main(["serve", "--host", "0.0.0.0", "--data-dir", str(tmp_path)])
    assert code == 2 and "refusing to serve on 0.0.0.0" in caplog.text


@pytest.mark.parametrize("token", ["x", "s3cret", "a" * 15])
def test_a_short_token_is_refused_with_the_reason(tmp_path, token: str) -> None:
    for host in ("127.0.0.1", "0.0.0.0"):
        settings = Settings(data_dir=tmp_path, host=host, auth_token=token)
        with pytest.raises(ServeRefusedError, match=f"has {len(token)} characters, at least 16"):
            check_exposure(settings)
    assert check_exposure(Settings(data_dir=tmp_path, auth_token="a" * 16)) is None


def test_serve_refuses_a_short_token_before_binding(tmp_path, monkeypatch, caplog) -> None:
    monkeypatch.setenv("ATCONSOLE_AUTH_TOKEN", "x")
    monkeypatch.setattr("uvicorn.Server.run", lambda *a, **k: pytest.fail("must not start"))
    with caplog.at_level(logging.ERROR):
        code = main(["serve", "--data-dir", str(tmp_path)])
    assert code == 2 and "ATCONSOLE_AUTH_TOKEN has 1 characters" in caplog.text
