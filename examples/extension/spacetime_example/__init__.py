"""spacetime_example: one constraint, one objective and one transcription of its own, outside spacetime.

Importing the package registers them by name (`joint_displacement`, `jerk_squared`,
`backward-euler`); installed (`pip install examples/extension`), its entry points make those names
usable in problem files without an import of the user's; not installed, a problem file names them
"spacetime_example:Class" and the command allows the import (`spacetime solve problem.toml
--allow-module spacetime_example`, with this folder on PYTHONPATH).
"""

from spacetime_example.backward_euler import BackwardEuler
from spacetime_example.jerk_squared import JerkSquared
from spacetime_example.joint_displacement import JointDisplacement

__all__ = ["BackwardEuler", "JerkSquared", "JointDisplacement"]
