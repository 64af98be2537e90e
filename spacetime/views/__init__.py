"""Views of solved motions: the meshcat scene and live viewer, plots, the standalone HTML report.
"""

from spacetime._lazy import lazy_exports

_PUBLIC = {
    "spacetime.views.live": ("LiveView", "live_view"),
    "spacetime.views.page": ("animation_html",),
    "spacetime.views.report": ("report_html", "write_report"),
}
__getattr__, __dir__, __all__ = lazy_exports(__name__, _PUBLIC)
