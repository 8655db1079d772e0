"""A discretely supported rail: a Timoshenko (or Euler–Bernoulli) rail on pads, sleepers and
ballast every d, as an infinite periodic track (a ring of N bays, Bloch-sampled).

* :mod:`.params` -- the parameters (:class:`DiscreteTrackParams`);
* :mod:`.cell` -- the finite-element bay and its Bloch-reduced matrices;
* :mod:`.frequency` -- the stationary point receptance alpha(f; s), the static compliance
  k^-1(s) and the closed-form pinned–pinned frequency;
* :mod:`.modal` -- the ring's complex modes and their residual flexibility;
* :mod:`.moving` -- the moving-load response (the RailResponse protocol of track_model.track).
"""
