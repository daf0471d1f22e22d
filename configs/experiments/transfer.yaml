# E5 transfer (shared.experiments.protocol.TransferProtocol): collect on the stand-in, strip
# the contact labels (hardware has no contact sensors), fine-tune the shipped model with its
# contact head frozen (thrustwalk train --init ... --freeze-contact), and compare before/after
# offline (thrustwalk eval offline on held-out stand-in episodes) and closed loop (cat gait).
domain: experiments/hardware_standin.yaml
base_model: null          # null: crd.checkpoint (the shipped models/crd_default.npz)
train_episodes: 24        # thrustwalk collect on the stand-in (split train/val/test by episode)
train_seed: 500
heldout_episodes: 6       # a separate collection, never trained on
heldout_seed: 600
train_overrides: []       # extra --set for the fine-tuning, e.g. crd.train.max_epochs=30
closed_loop:
  scenario: cat
  controllers: [none, nominal, crd]
  seeds: [0]
  duration_s: null
