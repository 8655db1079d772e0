"""Input and output: what a user names as a scenario, run results written atomically, SSP
archives, output locations checked before work starts."""
