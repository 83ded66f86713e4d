# Table 2 (E2) rows for the map-based NS-DWA and NS-DWA with APP's circles in its costmap: the same episodes
# as recipes/eval_table2.yaml (seed 2024), ground-truth tracks (DWA + APP reads them; plain DWA reads none).
name: table2_dwa
episodes: 100
seed: 2024
trackers: [gt]
scenarios:
  Building 1-20: {scenario: building1_pd_20}
  Building 2-20: {scenario: building2_pd_20}
  Building 3-20: {scenario: building3_pd_20}
  Building 1-100: {scenario: building1_pd_100}
  Building 2-100: {scenario: building2_pd_100}
  Building 3-100: {scenario: building3_pd_100}
models:
  NS-DWA: {strategy: dwa}
  NS-DWA+APP: {strategy: dwa_app}
