#!/usr/bin/env bash
# The demo: generates the sample session and corpus with the virtual speaker,
# then runs every pipeline step that exists on them. Called by ./dev.sh demo.
set -euo pipefail
BUILD_DIR=${1:-build}
FACEWORK="$BUILD_DIR/cli/facework"
OUT="$BUILD_DIR/demo"
rm -rf "$OUT/session" "$OUT/corpus"
mkdir -p "$OUT"
echo "== facework demo: outputs in $OUT"
"$FACEWORK" synth session "$OUT/session"
"$FACEWORK" synth corpus "$OUT/corpus"
"$FACEWORK" run --session "$OUT/session"
# Markers from another system enter at the 3-D beads: the exported C3D,
# imported back into a folder of its own.
"$FACEWORK" import --session "$OUT/session" --out "$OUT/session/derived_imported" "$OUT/session/derived/beads.c3d"
# A hand correction, on a copy of the tracks: the first likely swap the
# tracker reported, swapped over the 10 frames from there, then triangulated.
# (Only to show the commands: whether a reported swap is real is for the user
# to judge, in the camera views.)
FIXED="$OUT/session/derived_fixed"
rm -rf "$FIXED" && mkdir -p "$FIXED"
cp -r "$OUT/session/derived/tracks" "$OUT/session/derived/calibration.json" "$FIXED/"
IFS=, read -r _ FRAME CAMERA BEAD RIVAL < <(grep -m1 '^ambiguous,' "$FIXED/tracks/events.csv" || true)
if [[ -n "${RIVAL:-}" ]]; then
  "$FACEWORK" fix-tracks --session "$OUT/session" --out "$FIXED" --swap "$CAMERA:$BEAD:$RIVAL:$FRAME-$((FRAME + 9))"
  "$FACEWORK" triangulate --session "$OUT/session" --out "$FIXED"
fi
# Tracking started from a frame labelled by hand instead of from the gluing
# chart: the virtual user's clicks on frame 0 (labels/hand_labels.csv), into
# a folder of its own.
HAND="$OUT/session/derived_hand"
rm -rf "$HAND"
"$FACEWORK" track --session "$OUT/session" --out "$HAND" --hand-labels "$OUT/session/labels/hand_labels.csv"
# The HMM stage on the corpus: the phasing loop, then synthesis evaluated,
# with plain MLPG and with global variance.
"$FACEWORK" phase "$OUT/corpus" --models "$OUT/corpus/models"
"$FACEWORK" evaluate "$OUT/corpus" --models "$OUT/corpus/models"
"$FACEWORK" evaluate "$OUT/corpus" --models "$OUT/corpus/models" --gv
cat <<SUMMARY
== done
   session (what a real recording holds): $OUT/session
     frames:        $OUT/session/frames/<camera>/
     board footage: $OUT/session/calibration/
     audio, labels: $OUT/session/audio/ $OUT/session/labels/
     ground truth:  $OUT/session/ground_truth/ (never read by the pipeline)
   corpus for the HMM stage:          $OUT/corpus
     trained models, phasing model:      $OUT/corpus/models/ (cmp.mmf dur.mmf trees.inf dur.inf phasing_model.json gv.json)
   pipeline outputs:                  $OUT/session/derived/
     calibration, 2-D tracks, 3-D beads: calibration.json tracks/ beads_3d*.ftraj beads.c3d
     head pose, fitted mesh, model:      head_pose.ftraj face_fitted.obj model.json
     articulation (model-based):         articulation/<utterance>.csv, mesh/frame_*.obj
   a hand correction of the tracks, on a copy: $OUT/session/derived_fixed/ (tracks/edits.json)
   tracks started from hand labels:   $OUT/session/derived_hand/tracks/ (from labels/hand_labels.csv)
SUMMARY
