"""The networks, one architecture per file: ``yolo_easb`` (YOLOv5-seg / YOLO-EASB) and ``srcnn`` (improved and original SRCNN)."""
