# A user's LabelMe folder (images + JSON):  python -m training model=yolo_easb data=labelme data.root=/path/to/folder
# Uses <root>/splits/{train,val,test}.txt if present, else a seeded 7:2:1 shuffle of <root>/*.json.
defaults:
  - synth_seg
  - _self_

root: null               # required: the folder of LabelMe JSON files
auto_generate: null      # your data: never generated
