"""Start-apex error: the robot's estimate of the apex it starts from is off;
the case reaches the same goal apex from the true one. (A height error alone
is a ground offset exactly, so the named case sets use speed errors only.)"""

from __future__ import annotations

from .base import DisturbanceKind, Param


class ApexError(DisturbanceKind):
    name = "apex_error"
    always_written = True
    text = "true start apex minus the estimate"
    params = (
        Param("height_error", 0.0, "l0", "start apex height error"),
        Param("speed_error", 0.0, "sqrt(g l0)", "start apex speed error"),
    )

    def start(self, values, h, v):
        return h + values["height_error"], v + values["speed_error"]

    def label(self, values):
        if not self.is_set(values):
            return ""
        return f"apex error {values['height_error']:+.3f} {values['speed_error']:+.3f}"
