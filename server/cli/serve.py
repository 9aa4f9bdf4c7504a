"""`atconsole serve`: the console on its embedded default (simulated devices, the microwave).

It refuses to start when a real device is configured, the address is not loopback and no
ATCONSOLE_AUTH_TOKEN is set (server/core/exposure.py). Browser websockets are pinged every
WS_PING_INTERVAL_S and closed after WS_PING_TIMEOUT_S without an answer, so a console that
goes silent loses control within 2 s (server/safety/lease.py).
"""

from __future__ import annotations

import argparse
import logging

logger = logging.getLogger(__name__)

WS_PING_INTERVAL_S = 0.5
WS_PING_TIMEOUT_S = 1.0


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--host", default=None, help="listen address (default ATCONSOLE_HOST or 127.0.0.1)"
    )
    parser.add_argument(
        "--port", type=int, default=None, help="port (default ATCONSOLE_PORT or 8000)"
    )
    parser.add_argument(
        "--data-dir", default=None, help="data directory (default ATCONSOLE_DATA_DIR)"
    )


def run(args: argparse.Namespace) -> int:
    import uvicorn

    from server.core.exposure import ServeRefusedError, check_exposure
    from server.core.log_redaction import install_redaction
    from server.core.settings import Settings
    from server.web.app import console_url, create_app

    overrides = {
        k: v
        for k, v in {"host": args.host, "port": args.port, "data_dir": args.data_dir}.items()
        if v is not None
    }
    settings = Settings(**overrides)
    try:
        warning = check_exposure(settings)
    except ServeRefusedError as e:
        logger.error("%s", e)
        return 2
    if warning:
        logger.warning("%s", warning)
    from operator_ui import CellLayoutError
    from operator_ui.cell import cell_path, load

    try:
        load(cell_path(settings.cell))  # a bad ATCONSOLE_CELL stops here, named, not in startup
    except CellLayoutError as e:
        logger.error("ATCONSOLE_CELL: %s", e)
        return 2
    from server.storage import StorageError
    from server.storage.schema import check_database

    try:
        check_database(settings.database_url)  # unreachable or too new: said here, not in startup
    except StorageError as e:
        logger.error("ATCONSOLE_DATABASE_URL: %s", e)
        return 2
    logger.info("serving the console at %s (data in %s)", console_url(settings), settings.data_dir)
    config = uvicorn.Config(
        create_app(settings),
        host=settings.host,
        port=settings.port,
        log_level="info",
        ws="websockets-sansio",
        ws_ping_interval=WS_PING_INTERVAL_S,
        ws_ping_timeout=WS_PING_TIMEOUT_S,
    )
    install_redaction((settings.auth_token,))  # uvicorn has set up its loggers by now
    uvicorn.Server(config).run()
    return 0
