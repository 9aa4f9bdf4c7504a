"""HTML pages: the console (the viser viewer) and the upload form."""

from __future__ import annotations

from importlib.resources import files

from fastapi import APIRouter
from fastapi.responses import HTMLResponse, RedirectResponse, Response

from server.deps import ConsoleDep

router = APIRouter(tags=["pages"])
_PAGES = files("operator_ui") / "pages"
SAFETY_BAR_PATH = "/console/safety-bar.js"
SAFETY_BAR_TAG = f'<script src="{SAFETY_BAR_PATH}" defer></script>'
"""The console's E-STOP and hold-to-run enable, pinned over the viewer (its page's head)."""


@router.get("/", include_in_schema=False)
def index() -> RedirectResponse:
    return RedirectResponse("/viewer/")


@router.get("/upload", response_class=HTMLResponse)
def upload_page(console: ConsoleDep) -> HTMLResponse:
    html = _PAGES.joinpath("upload.html").read_text()
    return HTMLResponse(html.replace("{{MAX_MB}}", f"{console.settings.max_upload_mb:g}"))


@router.get(SAFETY_BAR_PATH, include_in_schema=False)
def safety_bar() -> Response:
    script = _PAGES.joinpath("safety_bar.js").read_text()
    return Response(script, media_type="text/javascript", headers={"Cache-Control": "no-cache"})


@router.get("/api/health")
def health(console: ConsoleDep) -> dict[str, object]:
    return {
        "status": "ok",
        "robot_updates": console.robot_updates,
        # The consoles' default component (new browsers open on it), not any one browser's.
        "selected": console.targets.selected_component,
    }
