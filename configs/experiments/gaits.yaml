# E3 (cat gait, 1.5 Hz, narrow) and E4 (normal-width trot): closed-loop episodes of the stock
# scenarios, no pushes (thrustwalk.experiments.protocol.GaitsProtocol). duration_s [s], null: the
# scenario's own (20 s). With the nominal sim.domain one seed is one deterministic episode.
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
