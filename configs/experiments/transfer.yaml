# E5 transfer (thrustwalk.experiments.protocol.TransferProtocol): collect on the stand-in, strip
# the contact labels (hardware has no contact sensors), fine-tune the shipped model with its
# contact head frozen (thrustwalk train --init ... --freeze-contact), and compare before/after
# offline (thrustwalk eval offline on held-out stand-in episodes) and closed loop (cat gait).
domain: experiments/hardware_standin.yaml
base_model: null          # checkpoint to fine-tune; null: crd.checkpoint (models/crd_default.npz)
train_episodes: 24        # episodes collected on the stand-in for fine-tuning (split train/val/test)
train_seed: 500           # their collection seed
heldout_episodes: 6       # a separate collection, never trained on
heldout_seed: 600         # its collection seed
train_overrides: [crd.train.frozen_trunk_layers=3]   # extra --set for the fine-tuning (docs/decisions.md)
closed_loop:
  scenario: cat
  controllers: [none, nominal, crd]
  seeds: [0]
  duration_s: null
