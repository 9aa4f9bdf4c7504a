"""HTML pages: the console (the viser viewer) and the upload form."""

from __future__ import annotations

from importlib.resources import files

from fastapi import APIRouter, Request
from fastapi.responses import HTMLResponse, RedirectResponse, Response

from server.uploads.free_spot import default_position
from server.web.deps import ConsoleDep
from server.web.schemas.pages import HealthBody

router = APIRouter(tags=["pages"])
_PAGES = files("operator_ui") / "pages"
SAFETY_BAR_PATH = "/console/safety-bar.js"
STATUS_STRIP_PATH = "/console/status-strip.js"
RENDER_QUALITY_PATH = "/console/render-quality.js"
VIEW_KEYS_PATH = "/console/view-keys.js"
VIEWER_HEAD_TAGS = (
    # Not deferred: it must run before viser's module script creates the WebGL context.
    f'<script src="{RENDER_QUALITY_PATH}"></script><script src="{VIEW_KEYS_PATH}" defer></script>'
    f'<script src="{SAFETY_BAR_PATH}" defer></script>'
    f'<script src="{STATUS_STRIP_PATH}" defer></script>'
)
"""Added to the viewer page's head: the render quality (drawing "fast" on a software renderer),
the console's E-STOP and hold-to-run enable, pinned over the viewer, the status strip under
them, and the camera views' keys."""


@router.get("/", include_in_schema=False)
def index(request: Request) -> RedirectResponse:
    query = request.url.query  # kept: e.g. ?render=full reaches the viewer page
    return RedirectResponse("/viewer/" + (f"?{query}" if query else ""))


@router.get(
    "/upload",
    response_class=HTMLResponse,
    responses={200: {"description": "the upload form (HTML)"}},
)
def upload_page(console: ConsoleDep) -> HTMLResponse:
    html = _PAGES.joinpath("upload.html").read_text()
    for axis, value in zip("XYZ", default_position(console), strict=True):
        html = html.replace("{{POS_" + axis + "}}", f"{round(value, 3):g}")
    return HTMLResponse(html.replace("{{MAX_MB}}", f"{console.settings.max_upload_mb:g}"))


def _script(name: str) -> Response:
    script = _PAGES.joinpath(name).read_text()
    return Response(script, media_type="text/javascript", headers={"Cache-Control": "no-cache"})


@router.get(SAFETY_BAR_PATH, include_in_schema=False)
def safety_bar() -> Response:
    return _script("safety_bar.js")


@router.get(STATUS_STRIP_PATH, include_in_schema=False)
def status_strip() -> Response:
    return _script("status_strip.js")


@router.get(RENDER_QUALITY_PATH, include_in_schema=False)
def render_quality() -> Response:
    return _script("render_quality.js")


@router.get(VIEW_KEYS_PATH, include_in_schema=False)
def view_keys() -> Response:
    return _script("view_keys.js")


@router.get("/api/health")
def health(console: ConsoleDep) -> HealthBody:
    return HealthBody(
        status="ok",
        robot_updates=console.robot_updates,
        # The consoles' default component (new browsers open on it), not any one browser's.
        selected=console.targets.selected_component,
    )
