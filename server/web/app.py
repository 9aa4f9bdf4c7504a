"""Builds the FastAPI app: API routes, pages and the relayed viser viewer on one origin."""

from __future__ import annotations

import io
import logging
from collections.abc import AsyncIterator, Iterator
from contextlib import asynccontextmanager, contextmanager

from fastapi import FastAPI

from server.console.runtime import ConsoleRuntime
from server.core.log_redaction import install_redaction
from server.core.origins import WILDCARD_HOSTS, OriginPolicy
from server.core.settings import Settings, get_settings
from server.uploads.parse_pool import ParsePool
from server.web import database_errors, error_handlers, validation_errors
from server.web.auth import TokenAuth
from server.web.body_limit import BodySizeLimit
from server.web.client_header import ClientIdentity
from server.web.head_requests import HeadAsGet
from server.web.routes import (
    calibration,
    cell,
    components,
    control,
    demos,
    jobs,
    lock,
    pages,
    teleop,
    trials,
)
from server.web.same_origin import SameOriginGuard
from server.web.upload_admission import UploadAdmission
from server.web.viewer_relay import viewer_router

logger = logging.getLogger(__name__)
FORM_OVERHEAD_BYTES = 256 * 1024  # the upload's text fields and multipart framing
ROUTE_MODULES = (components, jobs, lock, trials, teleop, control, calibration, cell, demos, pages)
UPLOAD_PATHS = ("/api/components", "/api/components/preview")  # the routes that take a mesh


def console_url(settings: Settings) -> str:
    """The URL an operator opens: http://host:port/ (127.0.0.1 when listening everywhere)."""
    host = "127.0.0.1" if settings.host in WILDCARD_HOSTS else settings.host
    if ":" in host:
        host = f"[{host}]"
    return f"http://{host}:{settings.port}/"


@contextmanager
def _internal_viser_quiet() -> Iterator[None]:
    """viser prints a banner naming its internal port, and its websocket server logs it: neither
    is the URL to open (the console's is), so both are kept out of the start-up output."""
    import rich

    logging.getLogger("websockets.server").setLevel(logging.WARNING)
    console = rich.get_console()
    saved = console._file  # None: rich's default, sys.stdout at the time of writing
    console.file = io.StringIO()
    try:
        yield
    finally:
        console._file = saved


def create_app(settings: Settings | None = None) -> FastAPI:
    """The console app; its lifespan starts the store, jobs, drivers and the viser server."""
    settings = settings or get_settings()

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        install_redaction((settings.auth_token,))
        with _internal_viser_quiet():
            console = ConsoleRuntime(settings)
        console.start()
        app.state.console = console
        app.state.parse_pool = ParsePool(
            settings.parse_workers,
            settings.upload_parse_queue,
            settings.upload_parse_cpu_s,
            settings.upload_parse_memory_mb,
        )
        everywhere = " (listening on all interfaces)" if settings.host in WILDCARD_HOSTS else ""
        logger.info("console ready at %s%s", console_url(settings), everywhere)
        logger.debug("internal viser server on 127.0.0.1:%d", console.viser.get_port())
        try:
            yield
        finally:
            console.stop()

    app = FastAPI(title="atconsole", version="0.1.0", lifespan=lifespan)
    validation_errors.install(app)
    error_handlers.install(app)
    database_errors.install(app)
    for module in ROUTE_MODULES:
        app.include_router(module.router)
    app.include_router(
        viewer_router(
            lambda: app.state.console.viser.get_port(),
            head_extra=pages.VIEWER_HEAD_TAGS,
            upstream_headers=lambda: app.state.console.viewer_gate.headers(),
        )
    )
    # Added innermost first: a request passes the token check, then the origin check, then the
    # body cap, then the uploads' shared budget; HEAD is turned into GET last.
    app.add_middleware(HeadAsGet)
    request_max = settings.max_upload_bytes + FORM_OVERHEAD_BYTES
    app.add_middleware(
        UploadAdmission,
        paths=UPLOAD_PATHS,
        budget_bytes=max(settings.upload_inflight_bytes, request_max),
        request_max_bytes=request_max,
    )
    app.add_middleware(BodySizeLimit, max_bytes=request_max)
    app.add_middleware(ClientIdentity)
    policy = OriginPolicy(settings.extra_origins, settings.host)
    app.add_middleware(SameOriginGuard, policy=policy)
    if settings.auth_token:
        app.add_middleware(TokenAuth, token=settings.auth_token)  # outermost: checked first
    return app
