# Snap training that fits this 2-core CPU: 64³ input over the 160 mm crop, base width 8.
mode: vol
input_size: 64
base_width: 8
levels: 4
deep_supervision: 2
affine: true
dropout: 0.1
lr: 0.001
epochs: 20
steps_per_epoch: 0
jitter_mm: 5.0
rotation_deg: 10.0
scale: 0.1
template_resolution: standard
checkpoint_every: 50
