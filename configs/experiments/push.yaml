# Push recovery: E2 (the paper's push) and the sweep (thrustwalk.experiments.protocol.PushProtocol).
# Every trial is the scenario below with ONE push; the recovery criterion (band 8°, hold 0.5 s)
# is defined once in thrustwalk/experiments/criteria.py and is the same for every controller.
scenario: push          # configs/scenarios/push.yaml: normal-width trot, 0.3 m/s
onset_s: 2.0            # push onset of seed 0 [s]
duration_s: 0.5         # push duration [s]
window_s: 3.0           # the episode ends this long after the push ends [s]
# A trial's seed k sets sim.seed = k and moves the onset by (k mod phases) / phases of a gait
# period (trot 3 Hz: 0, 0.067, ..., 0.267 s). Seed 0 is the paper's onset.
phases: 5
controllers: [none, nominal, crd]
e2:
  force_n: 15.0         # push force [N]
  direction: "+y"
  seeds: [0]
sweep:
  forces_n: [5.0, 10.0, 15.0, 20.0, 25.0, 30.0, 35.0, 40.0]   # [N]
  directions: ["+y", "-y", "+x", "-x"]
  seeds: [0, 1, 2, 3, 4]
