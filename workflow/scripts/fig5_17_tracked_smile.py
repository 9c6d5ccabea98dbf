"""Rule fig5_17_tracked_smile: tracked smile frames and error over time (thesis Fig. 5.17)."""

from pathlib import Path

import pandas as pd

from fourdface.io.landmarks import read_landmark_track
from fourdface.track.evaluate import tracking_errors
from fourdface.track.figures import tracked_smile_figure
from fourdface.track.flow import track_sequence_flow
from fourdface.track.sequence import cleaned_frame_paths, read_annotation
from fourdface.workflow import log_to_rule_log

log_to_rule_log(snakemake)
inp = snakemake.input
smile = cleaned_frame_paths(Path(inp.smile_qc).parent)
_, smile_points, _ = read_landmark_track(inp.smile_tracks)
shown = [0, len(smile) // 2, len(smile) - 1]
convo = cleaned_frame_paths(Path(inp.convo_qc).parent)
_, truth, _ = read_landmark_track(Path(inp.convo_truth) / "landmarks.csv")
_, tracked, _ = read_landmark_track(inp.convo_tracks)
flow = track_sequence_flow(convo, *read_annotation(inp.convo_annotation))
errors = {
    "3D neighbourhood descriptors (5.5)": tracking_errors(tracked, truth),
    "2D optical flow on renders": tracking_errors(flow.points, truth),
}
tracked_smile_figure(
    [smile[k] for k in shown],
    smile_points[shown],
    [f"frame {k}" for k in shown],
    errors,
    snakemake.params.fps,
    snakemake.output.png,
)
pd.concat([e.assign(method=name) for name, e in errors.items()]).to_csv(
    snakemake.output.csv, index=False
)
