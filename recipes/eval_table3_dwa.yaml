# Table 3 (E3) rows for the map-based NS-DWA and NS-DWA with APP's circles in its costmap: the same episodes
# as recipes/eval_table3.yaml (seed 2024), ground-truth tracks (DWA + APP reads them; plain DWA reads none).
name: table3_dwa
episodes: 100
seed: 2024
trackers: [gt]
scenarios:
  E. Map ED-35: {scenario: empty_ed_35}
  E. Map ED-50: {scenario: empty_ed_50}
  E. Map ED-70: {scenario: empty_ed_70}
models:
  NS-DWA: {strategy: dwa}
  NS-DWA+APP: {strategy: dwa_app}
