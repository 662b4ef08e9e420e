"""The MuJoCo engine: model building (:mod:`.model`), the passive-force hook (:mod:`.hook`), the
simulation loop (:mod:`.sim`) and batched rollouts over threads (:mod:`.batch`). Depends on
:mod:`petrel_mj.hydro`, :mod:`petrel_mj.params` and :mod:`petrel_mj.frames` only."""
