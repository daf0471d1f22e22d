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
# the fine-tuning step: 3e-4 had the lowest validation loss of {1e-3, 3e-4, 1e-4} on the stand-in
# training collection's val split (findings.md, session 11); the from-scratch 1e-3 was used before
train_overrides: [crd.train.lr=0.0003]   # extra --set for the fine-tuning
closed_loop:
  scenario: cat
  controllers: [none, nominal, crd]
  seeds: [0]
  duration_s: null
