"""The one error type for bad scenario data: it names the file, the key and the value."""

from __future__ import annotations

from pathlib import Path

from solvers.errors import ArmBenchError


class ScenarioError(ArmBenchError, ValueError):
    """A malformed scenario or rules file, or a scenario that cannot be run.

    Parameters
    ----------
    path : str or Path
        The file at fault.
    key : str
        The key within it, dotted (``"obstacles[0].radius_mm"``), or ``"(file)"``.
    value : object
        The offending value, as read.
    expected : str
        What would have been accepted.
    """

    def __init__(self, path: str | Path, key: str, value: object, expected: str) -> None:
        self.path, self.key, self.value, self.expected = str(path), key, value, expected
        shown = repr(value)
        # a 400-digit integer or a whole table: enough to find it (a long path and the
        # reason beside it, as a URDF's errors give, stay whole)
        if len(shown) > 240:
            shown = shown[:200] + f"... ({len(shown)} characters)"
        super().__init__(f"{path}: {key} = {shown}: expected {expected}")


class ModelError(ScenarioError):
    """A robot model or path built from values that cannot make one, where no file is at
    fault (a model made in code, or from a file already checked): ``owner`` stands where
    :class:`ScenarioError` names the file (``"PlanarArm"``, ``"PinocchioArm panda"``)."""

    def __init__(self, owner: str, key: str, value: object, expected: str) -> None:
        super().__init__(owner, key, value, expected)
