"""tandem_client: the standard-library-only Python client of tandem.

Scripting API (every name below has a docstring):

- messages: :mod:`tandem_client.msgs` (lcm-gen's codecs of lcmtypes/*.lcm), :func:`decode`;
- transport: :class:`Lcm` (UDP multicast publish/subscribe, LC02 and LC03), :func:`parse_url`;
- logs: :class:`EventLogReader`, :class:`EventLogWriter`, :func:`read_events`;
- analysis and plots: :func:`analyze_log`, :func:`format_report`, :func:`plot_log`,
  :func:`plot_gpmp`, :class:`Figure`; the animated replay :func:`animate_log` (an HTML page),
  with the URDF forward kinematics it draws with, :func:`load_urdf` (:mod:`tandem_client.urdf_fk`);
- sending poses: :func:`poses_from_csv`, :func:`send_poses`; a person who changes speed:
  :func:`warp_csv`, :func:`warp_rows` (:mod:`tandem_client.warp`);
- the C API through ctypes (:mod:`tandem_client.capi`, every function of tandem.h):
  :func:`load_library`, :class:`Gp`, :class:`Filter`, :class:`Model`, :class:`Tracker`,
  :class:`Recognizer`, :class:`StepInfo`.

Nothing here imports outside the Python standard library.
"""

from . import msgs
from .analysis import analyze_log, format_report, read_truth, report_json
from .animate import animate_log
from .capi import CApiError, CApiValueError, Filter, Gp, Model, Recognizer, StepInfo, Tracker, load_library
from .errors import InputError, TandemClientError
from .eventlog import Event, EventLogReader, EventLogWriter, read_events
from .lcm import Lcm, LcmError, multicast_available, parse_url
from .logplots import plot_log
from .msgs import DecodeError, decode
from .plots import plot_gpmp, read_csv_columns
from .sender import poses_from_csv, send_poses
from .svg import Axes, Figure
from .urdf_fk import load_urdf
from .warp import warp_csv, warp_rows

__all__ = ["msgs", "decode", "DecodeError", "Lcm", "LcmError", "parse_url", "multicast_available",
           "Event", "EventLogReader", "EventLogWriter", "read_events", "analyze_log", "format_report",
           "report_json", "read_truth", "warp_csv", "warp_rows", "plot_log", "plot_gpmp", "read_csv_columns", "poses_from_csv", "send_poses",
           "animate_log", "load_urdf",
           "load_library", "Gp", "Filter", "Model", "Tracker", "Recognizer", "StepInfo", "CApiError",
           "CApiValueError", "TandemClientError", "InputError", "Figure", "Axes"]
__version__ = "0.1.0"
