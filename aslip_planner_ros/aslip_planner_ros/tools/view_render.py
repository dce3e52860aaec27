"""A headless picture of what RViz shows of a plan: the plan_markers and
plan_path messages drawn as they are (their points, colours and kinds) in
the x-z plane, the view along -y of RViz's side view. Reads the messages
only (no ROS install needed: any object with their fields does)."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

# visualization_msgs/Marker types drawn here (the ones plan_markers uses).
LINE_STRIP, LINE_LIST, SPHERE_LIST, DELETEALL = 4, 5, 7, 3


def render_views(markers, path, out, title="") -> None:
    """PNG of a MarkerArray (markers) and a nav_msgs/Path (path, or None)."""
    fig, ax = plt.subplots(figsize=(9, 4.5), constrained_layout=True)
    ax.set_facecolor("#30343a")  # RViz's background, so the white nominal shows
    labelled = set()
    for m in markers.markers:
        if m.action == DELETEALL:
            continue
        color = (m.color.r, m.color.g, m.color.b, m.color.a)
        xs, zs = [p.x for p in m.points], [p.z for p in m.points]
        label = None if m.ns in labelled else m.ns
        labelled.add(m.ns)
        if m.type == LINE_STRIP:
            ax.plot(xs, zs, color=color, lw=1.2, label=label)
        elif m.type == LINE_LIST:
            for k in range(0, len(xs) - 1, 2):
                ax.plot(xs[k : k + 2], zs[k : k + 2], color=color, lw=1.0, label=label)
                label = None
        elif m.type == SPHERE_LIST:
            ax.scatter(xs, zs, s=40 * m.scale.x / 0.04, color=color, zorder=3, label=label)
    if path is not None and path.poses:
        ax.plot(
            [p.pose.position.x for p in path.poses],
            [p.pose.position.z for p in path.poses],
            ls="--",
            color="#7fd4ff",
            lw=1.0,
            label="plan_path (nominal)",
        )
    frame = markers.markers[-1].header.frame_id if markers.markers else ""
    ax.set(xlabel=f"x [m] ({frame})", ylabel="z [m]", title=title)
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend(fontsize=7, loc="lower right", facecolor="#30343a", labelcolor="white")
    fig.savefig(out, dpi=110)
    plt.close(fig)
