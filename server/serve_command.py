"""`atconsole serve`: the console on its embedded default (simulated devices, the microwave)."""

from __future__ import annotations

import argparse
import logging

logger = logging.getLogger(__name__)


def add_serve_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--host", default=None, help="listen address (default ATCONSOLE_HOST or 127.0.0.1)"
    )
    parser.add_argument(
        "--port", type=int, default=None, help="port (default ATCONSOLE_PORT or 8000)"
    )
    parser.add_argument(
        "--data-dir", default=None, help="data directory (default ATCONSOLE_DATA_DIR)"
    )


def run_serve(args: argparse.Namespace) -> int:
    import uvicorn

    from server.app import console_url, create_app
    from server.log_redaction import install_redaction
    from server.settings import Settings

    overrides = {
        k: v
        for k, v in {"host": args.host, "port": args.port, "data_dir": args.data_dir}.items()
        if v is not None
    }
    settings = Settings(**overrides)
    logger.info("serving the console at %s (data in %s)", console_url(settings), settings.data_dir)
    config = uvicorn.Config(
        create_app(settings),
        host=settings.host,
        port=settings.port,
        log_level="info",
        ws="websockets-sansio",
    )
    install_redaction((settings.auth_token,))  # uvicorn has set up its loggers by now
    uvicorn.Server(config).run()
    return 0
