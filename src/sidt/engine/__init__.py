"""The compiled kernels, one job per module.

* :mod:`~sidt.engine.abi`: the status codes and the per-member stats layout every kernel
  writes; :mod:`~sidt.engine.ring`: the ring buffer of the past and its (Hermite) reads;
  :mod:`~sidt.engine.members`: build-time variants of a loop and the batch driver;
  :mod:`~sidt.engine.specialize`: loop copies bound to user callables;
  :mod:`~sidt.engine.vector_sum`: fixed-order vector sums.
* :mod:`~sidt.engine.general`: the general kernel (every law, family, delay model and m),
  its kink location (:mod:`~sidt.engine.general_kinks`) and per-node / per-edge delays
  (:mod:`~sidt.engine.hetero`).
* :mod:`sidt.engine.fused`: the fused one-pass-per-step kernel (CSR blocks, stencil
  copies, located corners, the member loop).
* :mod:`~sidt.engine.lockstep`: batches of small networks, the member axis innermost.
* :mod:`~sidt.engine.select`: which kernel runs a batch (each kernel's ``supports``), and
  the memory it needs, checked before allocating; :func:`sidt.simulate_batch` is the front
  end that calls it.

The model's formulas come from :mod:`sidt.families` and :mod:`sidt.controllers`.
"""
