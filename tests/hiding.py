"""A simulated world whose scene camera does not see one object for a span of actions:
the occlusion cases of the belief (a block under the bar) and of the wrist camera's look
again (tests/run/test_hidden_block.py, tests/run/test_wrist_look.py)."""

from __future__ import annotations

from typing import Any


def hiding_world(scene: Any, obj: str, between: tuple[float, float]) -> Any:
    """A camera-sensed SimWorld whose scene camera does not see ``obj`` while the number
    of actions done is in ``[between[0], between[1])`` (the wrist camera's frames are not
    touched)."""
    from petrictl.run.simworld import SimWorld

    class Hiding(SimWorld):
        actions = 0

        def perform(self, *args: Any, **kwargs: Any) -> Any:
            self.actions += 1
            return super().perform(*args, **kwargs)

    world = Hiding(scene, sense="camera")
    seen = world.sensing.perceive  # the scene camera's one frame, perceived

    def perceive() -> Any:
        obs = seen()
        if between[0] <= world.actions < between[1]:
            obs.positions[obj] = None
            obs.visible[obj] = False
            obs.blobs[obj] = None
        return obs

    world.sensing.perceive = perceive  # type: ignore[method-assign]
    return world
