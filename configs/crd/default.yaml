# Contact Residual Dynamics (shared.config.crd.CrdConfig): the crd service, the network, its
# training, the dataset alignment and data collection. Override any field with --set, e.g.
#   thrustwalk train --data data/crd/train --out m.npz --set crd.train.alpha=0.2
checkpoint: models/crd_default.npz   # relative to the repo root; made by collect + train
net:
  hidden: [64, 128, 512, 64]   # the paper's per-leg subnet (24 inputs here, 21 in the paper) -> force 3 + contact 1
  sharing: shared              # one subnet for all legs, right legs mirrored (models/README.md)
train:
  seed: 0
  alpha: 0.1             # L = (1 - alpha) L_GRF + alpha BCE; L_GRF is ~3 for a zero predictor
  lr: 1.0e-3             # Adam, cosine decay to lr_min over max_epochs
  lr_min: 1.0e-5
  weight_decay: 0.0
  batch_size: 512
  max_epochs: 60
  patience: 25           # early stopping on val (noisy: 10 stopped at epoch 16, 25 found 24)
  grad_clip: 10.0
  split: [0.7, 0.15, 0.15]   # train / val / test, by episode, stratified by gait
  split_seed: 0
  target_scale: per_axis # L_GRF divisor: per_axis (axes weigh the same), common (the paper's plain norm)
  threads: 1             # torch threads; 2 is ~9x slower than 1 when the cores are shared
  swing_jacobian_weight: 10.0 # β of L_swing: a leg in the air must not answer its own thrust (loss.py; models/README.md)
  swing_jacobian_delta_n: 4.0 # the thrust step L_swing measures over [N]
data:
  nominal_rotor_drag: true   # same nominal model as the MPC (mpc.model.rotor_drag)
  # The nominal the target is taken against (= mpc.crd.moment_reference): the nominal MPC's
  # support model, so the CRD MPC is the nominal MPC plus a learned correction (models/README.md)
  moment_reference: support
  # ... standing on every foot (= mpc.model.contacts). ground_truth: on the sim's contacts,
  # which the robot cannot measure (shipped models before session 10)
  nominal_contacts: all_down
  fall_tilt_rad: 0.8         # drop the rest of an episode once |roll| or |pitch| exceeds this
  stride_ticks: 1            # every control tick is a sample
  target_window_ticks: null  # mean ω̇ over the MPC's step (mpc.dt_s = 5 ticks): what it uses
  max_tick_gap: 1            # consecutive states only (lockstep); hardware skips ticks: docs/hardware.md
collect:
  duration_s: 8.0
  gaits: [trot, cat]
  controller: nominal
  init_x_m: [-0.05, 0.05]    # paper: uniform x/y offsets of the default position
  init_y_m: [-0.05, 0.05]
  cmd_vx_m_s: [0.0, 0.35]    # covers the cat (0.2) and trot (0.3 m/s) scenarios
  n_pushes: [0, 2]           # paper: forces along x and y, random start, duration, magnitude
  push_start_s: [1.0, 6.5]
  push_duration_s: [0.1, 0.6]
  push_force_n: [5.0, 20.0]  # the E2 push (15 N, 0.5 s) lies inside
  excitation_std_n: 4.0      # random thrust on top of the MPC's (needs mpc.excitation)
  excitation_hold_s: 0.05
  extra_overrides: []
