# Tracker settings in the units of the PointRCNN detections shared with the KITTI tracking sequences
# (det/pointrcnn/<Class>/<seq>.txt): their scores are the detector's logits, about -1 to 16, not
# probabilities. Detections from 2.0 on may start tracks (at 2.0 the matched/unmatched ratio of the
# detections is about 4:1 for cars and 1.4:1 for pedestrians on the shared sequences; docs/kitti.md);
# those from 1.0 to 2.0 may only extend a confirmed track (the second pass, by IoU); below 1.0 they are
# dropped before tracking.
# The detector's 2D boxes are its 3D boxes projected to the image: a pedestrian's spans the whole cuboid,
# a median 1.56 times the labelled width (cars and cyclists: 0.99 and 0.93; docs/kitti.md), so pedestrian
# boxes are narrowed to 0.64 of their width about their centres (merged into the preset's pedestrian
# settings).
# Use on top of the vehicle preset:
#   stmot track ../shared/kitti -o results --preset vehicle --config config/kitti_pointrcnn.yaml
tracker:
  min_confidence: 1.0
  high_confidence: 2.0
  class_overrides:
    pedestrian: {box_width_scale: 0.64}
