"""Robot models, IK, trajectories and pick plans (arrives with the motion issue, #3)."""

__all__: list[str] = []
