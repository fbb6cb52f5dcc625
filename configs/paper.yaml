# The paper's setting (method.md §6, §11): 128³ at 1.25 mm, base 16, Adam 1e-4, 8k epochs — a GPU run.
mode: vol
input_size: 128
base_width: 16
levels: 5
deep_supervision: 2
affine: true
dropout: 0.1
lr: 0.0001
lr_schedule: constant
epochs: 8000
lambda_strain: 1.0
lambda_thickness: 10.0
jitter_mm: 5.0
rotation_deg: 10.0
scale: 0.1
template_resolution: standard
checkpoint_every: 200
