"""The campaign report: interactive HTML (plotly, offline) and PNG (matplotlib, Agg).

Figures are built from the plain views of :mod:`rimless.report.views` (arrays and labels), so
they do not depend on how the traces were made. Importing this package is light: plotly and
matplotlib are imported when a figure is built.
"""

from rimless.report.decimate import minmax_decimate, step_changes
from rimless.report.figures import (
    DETECTOR_COLOURS,
    file_heatmap_figure,
    metrics_bar_figure,
    model_validation_figures,
    wheel_figure,
)
from rimless.report.html import (
    ReportWriter,
    escape,
    failed_section,
    figure_block,
    figure_json,
    recording_section,
    table_html,
)
from rimless.report.png import figure_png
from rimless.report.views import (
    DetectorView,
    MetricTable,
    ModelValidationView,
    RecordingView,
    WheelView,
)

__all__ = [
    "DETECTOR_COLOURS",
    "DetectorView",
    "MetricTable",
    "ModelValidationView",
    "RecordingView",
    "ReportWriter",
    "WheelView",
    "escape",
    "failed_section",
    "figure_block",
    "figure_json",
    "figure_png",
    "file_heatmap_figure",
    "metrics_bar_figure",
    "minmax_decimate",
    "model_validation_figures",
    "recording_section",
    "step_changes",
    "table_html",
    "wheel_figure",
]
