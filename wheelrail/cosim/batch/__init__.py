"""The lockstep engine: B one-wheel cases advanced together as arrays over the case axis.

:mod:`.loop` (the per-case scalar loop solve, vectorised), :mod:`.updates` (its interface
updates and bracket), :mod:`.pair` (track and vehicle as one batched fixed point),
:mod:`.record` (running metrics and selected series), :mod:`.engine` (the time loop) and
:mod:`.device` (numpy, or CuPy on a GPU).  Scenarios become batches in
:mod:`wheelrail.model.batch`.
"""
