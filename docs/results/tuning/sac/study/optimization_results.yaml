study_name: rllab3
direction: maximize
objective: mean
seeds: [0, 1, 2]
n_trials: 12
states: {complete: 7, pruned: 5}
best_trial: 4
best_value: 486.68666666666667
best_params: {algo.learning_rate: 0.002789574430295683, algo.tau: 0.022790110416522014,
  algo.batch_size: 128}
trials:
- number: 0
  state: complete
  value: 441.87000000000006
  params: {algo.learning_rate: 0.0006466422717414558, algo.tau: 0.016409119617016146,
    algo.batch_size: 64}
  run_dirs: [trial_0000/seed=0, trial_0000/seed=1, trial_0000/seed=2]
- number: 1
  state: complete
  value: 359.3833333333334
  params: {algo.learning_rate: 0.0008996299860535253, algo.tau: 0.005539206377511998,
    algo.batch_size: 128}
  run_dirs: [trial_0001/seed=0, trial_0001/seed=1, trial_0001/seed=2]
- number: 2
  state: complete
  value: 353.1266666666667
  params: {algo.learning_rate: 0.0014773176334293555, algo.tau: 0.007917290934021538,
    algo.batch_size: 128}
  run_dirs: [trial_0002/seed=0, trial_0002/seed=1, trial_0002/seed=2]
- number: 3
  state: complete
  value: 134.14
  params: {algo.learning_rate: 0.00013449326615130812, algo.tau: 0.0010823069587789706,
    algo.batch_size: 256}
  run_dirs: [trial_0003/seed=0, trial_0003/seed=1, trial_0003/seed=2]
- number: 4
  state: complete
  value: 486.68666666666667
  params: {algo.learning_rate: 0.002789574430295683, algo.tau: 0.022790110416522014,
    algo.batch_size: 128}
  run_dirs: [trial_0004/seed=0, trial_0004/seed=1, trial_0004/seed=2]
- number: 5
  state: pruned
  value: 94.4
  params: {algo.learning_rate: 0.00088153780513692, algo.tau: 0.0017520759784129365,
    algo.batch_size: 64}
  run_dirs: [trial_0005/seed=0, trial_0005/seed=1, trial_0005/seed=2]
- number: 6
  state: complete
  value: 486.0566666666667
  params: {algo.learning_rate: 0.0002459125638339736, algo.tau: 0.020672824354689354,
    algo.batch_size: 128}
  run_dirs: [trial_0006/seed=0, trial_0006/seed=1, trial_0006/seed=2]
- number: 7
  state: pruned
  value: 300.6
  params: {algo.learning_rate: 0.0008171890156969397, algo.tau: 0.010963072160039625,
    algo.batch_size: 128}
  run_dirs: [trial_0007/seed=0, trial_0007/seed=1, trial_0007/seed=2]
- number: 8
  state: pruned
  value: 288.8
  params: {algo.learning_rate: 0.00033965402163917304, algo.tau: 0.005527187282910091,
    algo.batch_size: 64}
  run_dirs: [trial_0008/seed=0, trial_0008/seed=1, trial_0008/seed=2]
- number: 9
  state: pruned
  value: 156.6
  params: {algo.learning_rate: 0.000978618567468893, algo.tau: 0.0022773703426773417,
    algo.batch_size: 256}
  run_dirs: [trial_0009/seed=0, trial_0009/seed=1, trial_0009/seed=2]
- number: 10
  state: pruned
  value: 264.0
  params: {algo.learning_rate: 0.00024318538357292872, algo.tau: 0.004007820049655498,
    algo.batch_size: 128}
  run_dirs: [trial_0010/seed=0, trial_0010/seed=1, trial_0010/seed=2]
- number: 11
  state: complete
  value: 437.94666666666666
  params: {algo.learning_rate: 0.00014740345715533835, algo.tau: 0.024911580925893427,
    algo.batch_size: 128}
  run_dirs: [trial_0011/seed=0, trial_0011/seed=1, trial_0011/seed=2]
