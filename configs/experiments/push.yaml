# Push recovery: E2 (the paper's push) and the sweep (thrustwalk.experiments.protocol.PushProtocol).
# Every trial is the scenario below with ONE push; the recovery criterion (band 8°, hold 0.5 s)
# is defined once in thrustwalk/experiments/criteria.py and is the same for every controller.
scenario: push          # configs/scenarios/push.yaml: normal-width trot, 0.3 m/s
onset_s: 2.0            # paper: "following two seconds of trotting gait"
duration_s: 0.5         # paper: 0.5 s
window_s: 3.0           # the episode ends this long after the push ends
# A trial's seed k sets sim.seed = k and moves the onset by (k mod phases) / phases of a gait
# period (trot 3 Hz: 0, 0.067, ..., 0.267 s), so the seeds sample WHERE in the gait cycle the
# push lands. Seed 0 is the paper's onset. (With the nominal sim.domain the plant itself is
# deterministic: two seeds with the same onset would repeat the same episode.)
phases: 5
controllers: [none, nominal, crd]
e2:
  force_n: 15.0         # paper: 15 N along y
  direction: "+y"
  seeds: [0]
sweep:
  forces_n: [5.0, 10.0, 15.0, 20.0, 25.0, 30.0, 35.0, 40.0]
  directions: ["+y", "-y", "+x", "-x"]
  seeds: [0, 1, 2, 3, 4]
