# Table 4 row "YOLO-EASB + IAFFGA": no super-resolution.
defaults:
  - paper
  - _self_
stages:
  sr:
    where: "off"
