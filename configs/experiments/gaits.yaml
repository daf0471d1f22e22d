# E3 (cat gait, 1.5 Hz, narrow) and E4 (normal-width trot): closed-loop episodes of the stock
# scenarios, no pushes (thrustwalk.experiments.protocol.GaitsProtocol). duration_s null = the
# scenario's own (20 s). The stack is lockstep and the nominal sim.domain is fixed, so one seed
# is one deterministic episode.
cat:
  scenario: cat
  controllers: [none, nominal, crd]
  seeds: [0]
  duration_s: null
trot:
  scenario: trot
  controllers: [none, nominal, crd]
  seeds: [0]
  duration_s: null
