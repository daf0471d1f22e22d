# E5 transfer (thrustwalk.experiments.protocol.TransferProtocol): collect on the stand-in, strip
# the contact labels (hardware has no contact sensors), fine-tune the shipped model with its
# contact head frozen (thrustwalk train --init ... --freeze-contact), and compare before/after
# offline (thrustwalk eval offline on held-out stand-in episodes) and closed loop (cat gait).
domain: experiments/hardware_standin.yaml
base_model: null          # null: crd.checkpoint (the shipped models/crd_default.npz)
train_episodes: 24        # thrustwalk collect on the stand-in (split train/val/test by episode)
train_seed: 500
heldout_episodes: 6       # a separate collection, never trained on
heldout_seed: 600
# the fine-tuning: the first 3 of the 4 trunk layers frozen, the default step 1e-3, had the lowest
# validation loss on the stand-in training collection's val split of {0, 3, 4} frozen layers x
# {1e-3, 3e-4, 1e-4} (findings.md, session 11); before: nothing frozen but the contact head
train_overrides: [crd.train.frozen_trunk_layers=3]   # extra --set for the fine-tuning
closed_loop:
  scenario: cat
  controllers: [none, nominal, crd]
  seeds: [0]
  duration_s: null
