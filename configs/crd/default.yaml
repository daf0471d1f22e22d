# Contact Residual Dynamics (shared.config.crd.CrdConfig): the crd service, the network, its
# training, the dataset alignment and data collection. Override any field with --set, e.g.
#   thrustwalk train --data data/crd/train --out m.npz --set crd.train.alpha=0.2
checkpoint: models/crd_default.npz   # the model the crd service loads, relative to the repo root
net:
  hidden: [64, 128, 512, 64]   # hidden layer widths of the per-leg subnet (24 inputs -> force 3 + contact 1)
  sharing: shared              # shared: one subnet, right legs mirrored; mirror: front + rear pair; separate: four
train:
  seed: 0                # training seed
  alpha: 0.1             # L = (1 - alpha) L_GRF + alpha BCE; L_GRF is ~3 for a zero predictor
  lr: 1.0e-3             # Adam, cosine decay to lr_min over max_epochs
  lr_min: 1.0e-5
  weight_decay: 0.0
  batch_size: 512        # samples per step
  max_epochs: 60
  patience: 25           # early stopping: epochs without a better validation loss
  grad_clip: 10.0        # gradient norm clip
  split: [0.7, 0.15, 0.15]   # train / val / test, by episode, stratified by gait
  split_seed: 0          # seed of the episode split
  target_scale: per_axis # L_GRF divisor: per_axis (axes weigh the same), common (the paper's plain norm)
  threads: 1             # torch threads
  swing_jacobian_weight: 10.0 # β of L_swing: penalises a swinging leg's residual share moving with its own thrust (loss.py)
  swing_jacobian_delta_n: 4.0 # the thrust step L_swing measures over [N]
data:
  nominal_rotor_drag: true   # rotor drag in the nominal model (= mpc.model.rotor_drag)
  # Moment reference of the nominal the target is taken against (= mpc.crd.moment_reference):
  # support or com
  moment_reference: support
  # Feet that nominal stands on (= mpc.model.contacts): all_down or ground_truth (the sim's contacts)
  nominal_contacts: all_down
  fall_tilt_rad: 0.8         # drop the rest of an episode once |roll| or |pitch| exceeds this [rad]
  stride_ticks: 1            # every control tick is a sample
  target_window_ticks: null  # mean ω̇ over the MPC's step (mpc.dt_s = 5 ticks): what it uses
  max_tick_gap: 1            # largest tick gap inside a sample (1: consecutive states only; docs/hardware.md)
collect:
  duration_s: 8.0            # episode length [s]
  gaits: [trot, cat]         # alternated over the episodes
  controller: nominal        # the controller that collects
  init_x_m: [-0.05, 0.05]    # uniform initial base offset in x [m]
  init_y_m: [-0.05, 0.05]    # ... and in y [m]
  cmd_vx_m_s: [0.0, 0.35]    # uniform forward speed command [m/s]
  n_pushes: [0, 2]           # pushes per episode, along x or y, random sign
  push_start_s: [1.0, 6.5]   # [s]
  push_duration_s: [0.1, 0.6]  # [s]
  push_force_n: [5.0, 20.0]  # [N]
  excitation_std_n: 4.0      # random thrust on top of the MPC's, per prop [N] (mpc.excitation)
  excitation_hold_s: 0.05    # each draw held this long [s]
  extra_overrides: []        # extra --set for every collected episode
