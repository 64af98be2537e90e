"""The transcriptions by the name problem files give them."""

from spacetime.transcriptions.bspline import BSpline
from spacetime.transcriptions.transcription import FiniteDifferences, HermiteSimpson, MultipleShooting, Trapezoidal

TRANSCRIPTIONS = {cls.name: cls for cls in (FiniteDifferences, Trapezoidal, HermiteSimpson, MultipleShooting, BSpline)}
