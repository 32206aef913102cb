"""What the entry point and the launchers do around a run: compose and check every job before
Hydra starts (:mod:`.compose`, :mod:`.preflight`), decide what a job does with its directory
(:mod:`.plan`), run one job under its directory's lock (:mod:`.job`), and train a sweep's seeds
as one group (:mod:`.groups`, for ``hydra/launcher=vectorized``)."""
