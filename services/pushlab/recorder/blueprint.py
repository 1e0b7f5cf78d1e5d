"""The default blueprint of a recording: 3D view, top-down ZMP view, joint plots, event log."""

from __future__ import annotations

import rerun.blueprint as rrb
from pushlab.recorder import layout as L


def blueprint(robot: str) -> rrb.Blueprint:
    joint_plots = [
        rrb.TimeSeriesView(
            name=f"{group} angle (rad)",
            origin=L.JOINTS,
            contents=[f"+ {L.joint(j)}" for j in joints],
        )
        for group, joints in L.JOINT_GROUPS.items()
    ]
    ground = rrb.Vertical(
        rrb.Spatial2DView(name="ZMP, support polygon, capture point (top-down)", origin=L.TOP),
        rrb.TimeSeriesView(name="ZMP (m)", origin=f"{L.PLOTS}/zmp"),
        row_shares=[3, 2],
    )
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(
                rrb.Spatial3DView(name="robot", origin=L.world(robot)),
                rrb.TextLogView(name="events", origin=L.EVENTS),
                row_shares=[3, 1],
            ),
            ground,
            rrb.Vertical(*joint_plots),
            column_shares=[3, 2, 2],
        ),
        rrb.TimePanel(timeline=L.SIM_TIME),
        collapse_panels=False,
    )
