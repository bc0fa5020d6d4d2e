# Tracker settings in the units of the PointRCNN detections shared with the KITTI tracking sequences
# (det/pointrcnn/<Class>/<seq>.txt): their scores are the detector's logits, about -1 to 16, not
# probabilities. Detections below 2.0 are dropped before tracking (at 2.0 the matched/unmatched ratio of the
# detections is about 4:1 for cars and 1.4:1 for pedestrians on the shared sequences; docs/kitti.md).
# Use on top of the vehicle preset:
#   stmot track ../shared/kitti -o results --preset vehicle --config config/kitti_pointrcnn.yaml
tracker:
  min_confidence: 2.0
