"""Builds the FastAPI app: API routes, pages and the relayed viser viewer on one origin."""

from __future__ import annotations

import logging
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager

from fastapi import FastAPI

from server.auth import TokenAuth
from server.body_limit import BodySizeLimit
from server.client_identity import ClientIdentity
from server.console import ConsoleRuntime
from server.routes import calibration, components, control, jobs, lock, pages, teleop, trials
from server.settings import Settings, get_settings
from server.viewer_relay import viewer_router

logger = logging.getLogger(__name__)
FORM_OVERHEAD_BYTES = 256 * 1024  # the upload's text fields and multipart framing


def create_app(settings: Settings | None = None) -> FastAPI:
    """The console app; its lifespan starts the store, jobs, drivers and the viser server."""
    settings = settings or get_settings()

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        console = ConsoleRuntime(settings)
        console.start()
        app.state.console = console
        logger.info(
            "console ready (viser on 127.0.0.1:%d, relayed at /viewer/)", console.viser.get_port()
        )
        try:
            yield
        finally:
            console.stop()

    app = FastAPI(title="atconsole", version="0.1.0", lifespan=lifespan)
    routers = (components, jobs, lock, trials, teleop, control, calibration, pages)
    for module in routers:
        app.include_router(module.router)
    app.include_router(viewer_router(lambda: app.state.console.viser.get_port()))
    app.add_middleware(BodySizeLimit, max_bytes=settings.max_upload_bytes + FORM_OVERHEAD_BYTES)
    app.add_middleware(ClientIdentity)
    if settings.auth_token:
        app.add_middleware(TokenAuth, token=settings.auth_token)  # outermost: checked first
    return app
