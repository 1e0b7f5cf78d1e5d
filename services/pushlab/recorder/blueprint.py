"""The default blueprint of a recording: 3D view, top-down ZMP view, joint plots, event log."""

from __future__ import annotations

import rerun.blueprint as rrb

from pushlab.recorder import layout as L

TOP_EYE_HEIGHT_M = 2.5


def blueprint(robot: str) -> rrb.Blueprint:
    joint_plots = [
        rrb.TimeSeriesView(
            name=f"{group} angle (rad)",
            origin=L.JOINTS,
            contents=[f"+ {L.joint(j)}" for j in joints],
        )
        for group, joints in L.JOINT_GROUPS.items()
    ]
    # Looking down -z with x (forward) up the screen puts y (left) on the left: the feet are not
    # mirrored, as they would be in a 2D view (whose y axis points down).
    top = rrb.Spatial3DView(
        name="top-down: ZMP, support polygon, capture point, COM",
        origin=L.world(robot),
        contents=[f"+ {p}" for p in L.top_down(robot)],
        eye_controls=rrb.EyeControls3D(kind=rrb.Eye3DKind.Orbital, position=(0.0, 0.0, TOP_EYE_HEIGHT_M),
                                       look_target=(0.0, 0.0, 0.0), eye_up=(1.0, 0.0, 0.0),
                                       tracking_entity=L.com(robot)),
    )
    ground = rrb.Vertical(top, rrb.TimeSeriesView(name="ZMP (m)", origin=f"{L.PLOTS}/zmp"), row_shares=[3, 2])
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
