"""Mode codes of the ground-robot servo laws: ``Decision.info["mode"]`` holds the code, events
and figures print the name (read by swarm/metrics and swarm/viz/figures)."""

MODES: dict[str, int] = {"start": 0, "decoupling": 1, "bounded": 2, "depth": 3, "orientation": 4,
                         "track_T1": 5, "track_T2": 6, "hold": 7, "blend": 8, "homography": 9, "lost": 10, "search": 11}
MODE_NAMES: dict[int, str] = {v: k for k, v in MODES.items()}
