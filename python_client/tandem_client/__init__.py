"""tandem_client: the standard-library-only Python client of tandem.

Scripting helpers for tandem's outputs: SVG plots (:mod:`tandem_client.svg`) and plots of
tandem's CSV results (:mod:`tandem_client.plots`). Nothing here imports outside the Python
standard library.
"""

from .errors import TandemClientError
from .plots import plot_gpmp, read_csv_columns
from .svg import Axes, Figure

__all__ = ["TandemClientError", "Figure", "Axes", "plot_gpmp", "read_csv_columns"]
__version__ = "0.1.0"
