"""The HTTP service (FastAPI + uvicorn, extra ``service``): ``create_app(config)``; run it
with ``ssti-plan serve``. See docs/api.md."""

from ssti_plan.service.app import app_factory, create_app

__all__ = ["app_factory", "create_app"]
