"""One browser tab's lab, in four parts: its state (:mod:`.state`), the ghosts of the other
assembly modes (:mod:`.ghosts`), the GUI controls and their callbacks (:mod:`.controls`) and
the views that lay out boards and camera (:mod:`.views`); :class:`Session` (:mod:`.core`)
combines them with the update pipeline."""

from app.lab.session.core import Session
from app.lab.session.state import SessionState, Solved, Timing

__all__ = ["Session", "SessionState", "Solved", "Timing"]
