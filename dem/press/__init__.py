"""The virtual tablet press and hardness tester: tooling, stages, records and the protocol.

``tooling``: die and punches as engine walls.  ``filling``: clusters or particles placed in
the die.  ``records``: the micromechanics time series of a press run.  ``stages``: die filling,
compaction, unloading, ejection.  ``hardness``: the diametrical-compression test.
``protocol``: the chained protocol with branching and resume.
"""
