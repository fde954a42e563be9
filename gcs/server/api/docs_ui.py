"""The interactive API docs (``/docs``), served by the station itself.

FastAPI's own ``/docs`` page loads Swagger UI's script, stylesheet and icon from a CDN, so on a
boat without internet it is a blank page. Here the same page loads them from the
``swagger-ui-dist`` npm package in web/node_modules (web/package.json), which the station
already serves under ``/vendor`` as it does uPlot, with the same access rule: no token, since
neither the page nor the schema it reads holds vehicle data.

ReDoc (FastAPI's ``/redoc``) is not offered: it also loads its script and fonts from the
internet, and Swagger UI already shows the whole API.
"""

from __future__ import annotations

from fastapi import FastAPI
from fastapi.openapi.docs import get_swagger_ui_html

#: Where the dashboard's npm packages (web/node_modules) are served: uPlot, Swagger UI.
VENDOR_URL = "/vendor"
SWAGGER_UI = f"{VENDOR_URL}/swagger-ui-dist"


def install(app: FastAPI) -> None:
    """``/docs``: Swagger UI over ``app.openapi_url``, every file of it from this station.
    The app must be made with ``docs_url=None, redoc_url=None`` (FastAPI's CDN pages)."""
    openapi_url = app.openapi_url or "/openapi.json"

    @app.get("/docs", include_in_schema=False)
    async def swagger_ui():
        return get_swagger_ui_html(
            openapi_url=openapi_url, title=f"{app.title} – API docs",
            swagger_js_url=f"{SWAGGER_UI}/swagger-ui-bundle.js",
            swagger_css_url=f"{SWAGGER_UI}/swagger-ui.css",
            swagger_favicon_url=f"{SWAGGER_UI}/favicon-32x32.png",
            # no badge asking validator.swagger.io about the schema: offline it would only fail
            swagger_ui_parameters={"validatorUrl": None})
