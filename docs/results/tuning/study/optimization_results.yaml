study_name: rllab3
direction: maximize
objective: mean
seeds: [0, 1, 2]
n_trials: 40
states: {complete: 13, pruned: 27}
best_trial: 21
best_value: 438.43333333333334
best_params: {algo.lr: 0.00503249075595263, algo.policy.std: 4.129101111126953, baseline.value: 48.332228189118354}
trials:
- number: 0
  state: complete
  value: 224.54666666666665
  params: {algo.lr: 0.0022881136684755237, algo.policy.std: 4.433541515048307, baseline.value: 60.276337607164386}
  run_dirs: [trial_0000/seed=0, trial_0000/seed=1, trial_0000/seed=2]
- number: 1
  state: complete
  value: 233.22000000000003
  params: {algo.lr: 0.0022373901095679746, algo.policy.std: 2.830101396363976, baseline.value: 64.58941130666561}
  run_dirs: [trial_0001/seed=0, trial_0001/seed=1, trial_0001/seed=2]
- number: 2
  state: complete
  value: 184.88666666666668
  params: {algo.lr: 0.0012132675491046139, algo.policy.std: 5.404751504301439, baseline.value: 96.36627605010293}
  run_dirs: [trial_0002/seed=0, trial_0002/seed=1, trial_0002/seed=2]
- number: 3
  state: complete
  value: 139.79666666666665
  params: {algo.lr: 0.0008909044664452652, algo.policy.std: 4.854487709454656, baseline.value: 52.88949197529045}
  run_dirs: [trial_0003/seed=0, trial_0003/seed=1, trial_0003/seed=2]
- number: 4
  state: complete
  value: 206.79000000000005
  params: {algo.lr: 0.0025533788451512357, algo.policy.std: 5.590781510609636, baseline.value: 7.103605819788694}
  run_dirs: [trial_0004/seed=0, trial_0004/seed=1, trial_0004/seed=2]
- number: 5
  state: complete
  value: 67.78333333333335
  params: {algo.lr: 0.00016437275723723237, algo.policy.std: 0.6112011859217914, baseline.value: 83.2619845547938}
  run_dirs: [trial_0005/seed=0, trial_0005/seed=1, trial_0005/seed=2]
- number: 6
  state: pruned
  value: 28.8
  params: {algo.lr: 0.008464252827630286, algo.policy.std: 5.2850668153575056, baseline.value: 97.8618342232764}
  run_dirs: [trial_0006/seed=0, trial_0006/seed=1, trial_0006/seed=2]
- number: 7
  state: complete
  value: 135.13333333333333
  params: {algo.lr: 0.009541412354586892, algo.policy.std: 3.038136492391125, baseline.value: 78.05291762864555}
  run_dirs: [trial_0007/seed=0, trial_0007/seed=1, trial_0007/seed=2]
- number: 8
  state: pruned
  value: 54.61
  params: {algo.lr: 0.00019632702887198395, algo.policy.std: 4.019565617301382, baseline.value: 14.33532874090464}
  run_dirs: [trial_0008/seed=0, trial_0008/seed=1, trial_0008/seed=2]
- number: 9
  state: complete
  value: 407.9833333333333
  params: {algo.lr: 0.021880611398582373, algo.policy.std: 3.370165769625394, baseline.value: 41.46619399905236}
  run_dirs: [trial_0009/seed=0, trial_0009/seed=1, trial_0009/seed=2]
- number: 10
  state: complete
  value: 153.10999999999999
  params: {algo.lr: 0.021387445563201334, algo.policy.std: 2.92567864161308, baseline.value: 4.218734351396833}
  run_dirs: [trial_0010/seed=0, trial_0010/seed=1, trial_0010/seed=2]
- number: 11
  state: pruned
  value: 55.22
  params: {algo.lr: 0.022916446797308886, algo.policy.std: 1.0848830097946758, baseline.value: 52.019336797548554}
  run_dirs: [trial_0011/seed=0, trial_0011/seed=1, trial_0011/seed=2]
- number: 12
  state: pruned
  value: 53.57
  params: {algo.lr: 0.0035719995629127335, algo.policy.std: 2.4344982648489406, baseline.value: 33.540929056833036}
  run_dirs: [trial_0012/seed=0, trial_0012/seed=1, trial_0012/seed=2]
- number: 13
  state: pruned
  value: 62.68
  params: {algo.lr: 0.0006072581191424485, algo.policy.std: 2.9317550799201872, baseline.value: 73.50001410443002}
  run_dirs: [trial_0013/seed=0, trial_0013/seed=1, trial_0013/seed=2]
- number: 14
  state: pruned
  value: 27.0
  params: {algo.lr: 0.009533972370071343, algo.policy.std: 5.537437853480384, baseline.value: 50.80909247259342}
  run_dirs: [trial_0014/seed=0, trial_0014/seed=1, trial_0014/seed=2]
- number: 15
  state: complete
  value: 122.08333333333333
  params: {algo.lr: 0.0007533686110039509, algo.policy.std: 1.1728936484887669, baseline.value: 88.04031918519439}
  run_dirs: [trial_0015/seed=0, trial_0015/seed=1, trial_0015/seed=2]
- number: 16
  state: complete
  value: 97.72000000000001
  params: {algo.lr: 0.029865952672889017, algo.policy.std: 2.720217245449205, baseline.value: 35.03964432714332}
  run_dirs: [trial_0016/seed=0, trial_0016/seed=1, trial_0016/seed=2]
- number: 17
  state: pruned
  value: 100.27
  params: {algo.lr: 0.0004580398354322831, algo.policy.std: 1.6532277356994818, baseline.value: 52.406895806285945}
  run_dirs: [trial_0017/seed=0, trial_0017/seed=1, trial_0017/seed=2]
- number: 18
  state: pruned
  value: 42.85
  params: {algo.lr: 0.014295332248426421, algo.policy.std: 3.6829626825922945, baseline.value: 40.45372320921069}
  run_dirs: [trial_0018/seed=0, trial_0018/seed=1, trial_0018/seed=2]
- number: 19
  state: pruned
  value: 87.22
  params: {algo.lr: 0.0018716530565251628, algo.policy.std: 3.107901508485729, baseline.value: 81.53374646287001}
  run_dirs: [trial_0019/seed=0, trial_0019/seed=1, trial_0019/seed=2]
- number: 20
  state: pruned
  value: 25.1
  params: {algo.lr: 0.016765725452577797, algo.policy.std: 1.9327445630849196, baseline.value: 92.77254594633264}
  run_dirs: [trial_0020/seed=0, trial_0020/seed=1, trial_0020/seed=2]
- number: 21
  state: complete
  value: 438.43333333333334
  params: {algo.lr: 0.00503249075595263, algo.policy.std: 4.129101111126953, baseline.value: 48.332228189118354}
  run_dirs: [trial_0021/seed=0, trial_0021/seed=1, trial_0021/seed=2]
- number: 22
  state: pruned
  value: 49.67
  params: {algo.lr: 0.007114950103849102, algo.policy.std: 4.174902777608002, baseline.value: 77.47578216041913}
  run_dirs: [trial_0022/seed=0, trial_0022/seed=1, trial_0022/seed=2]
- number: 23
  state: pruned
  value: 49.02
  params: {algo.lr: 0.0077304697683438775, algo.policy.std: 4.100880949208765, baseline.value: 61.03856912903385}
  run_dirs: [trial_0023/seed=0, trial_0023/seed=1, trial_0023/seed=2]
- number: 24
  state: pruned
  value: 89.98
  params: {algo.lr: 0.0029489155069146603, algo.policy.std: 4.664497097763464, baseline.value: 20.776654258425094}
  run_dirs: [trial_0024/seed=0, trial_0024/seed=1, trial_0024/seed=2]
- number: 25
  state: pruned
  value: 84.61
  params: {algo.lr: 0.0037093795073206448, algo.policy.std: 2.447985051129711, baseline.value: 68.54973418804956}
  run_dirs: [trial_0025/seed=0, trial_0025/seed=1, trial_0025/seed=2]
- number: 26
  state: complete
  value: 141.62333333333333
  params: {algo.lr: 0.010168358545273587, algo.policy.std: 1.4231271536251802, baseline.value: 37.82310394042518}
  run_dirs: [trial_0026/seed=0, trial_0026/seed=1, trial_0026/seed=2]
- number: 27
  state: pruned
  value: 117.12
  params: {algo.lr: 0.0060731079171041195, algo.policy.std: 3.5097599794541052, baseline.value: 48.421977106128296}
  run_dirs: [trial_0027/seed=0, trial_0027/seed=1, trial_0027/seed=2]
- number: 28
  state: pruned
  value: 56.37
  params: {algo.lr: 0.003934084004857679, algo.policy.std: 5.458523742325963, baseline.value: 42.02457446307446}
  run_dirs: [trial_0028/seed=0, trial_0028/seed=1, trial_0028/seed=2]
- number: 29
  state: pruned
  value: 60.2
  params: {algo.lr: 0.0011956857614353724, algo.policy.std: 3.262372447474154, baseline.value: 46.324848024717014}
  run_dirs: [trial_0029/seed=0, trial_0029/seed=1, trial_0029/seed=2]
- number: 30
  state: pruned
  value: 54.82
  params: {algo.lr: 0.02966683102191297, algo.policy.std: 4.425823021548128, baseline.value: 30.96752727718798}
  run_dirs: [trial_0030/seed=0, trial_0030/seed=1, trial_0030/seed=2]
- number: 31
  state: pruned
  value: 88.28
  params: {algo.lr: 0.0045790066570247, algo.policy.std: 5.0150054512621, baseline.value: 59.040049884109735}
  run_dirs: [trial_0031/seed=0, trial_0031/seed=1, trial_0031/seed=2]
- number: 32
  state: pruned
  value: 57.89
  params: {algo.lr: 0.0013049445264778445, algo.policy.std: 3.904080193155119, baseline.value: 66.23544379136317}
  run_dirs: [trial_0032/seed=0, trial_0032/seed=1, trial_0032/seed=2]
- number: 33
  state: pruned
  value: 54.78
  params: {algo.lr: 0.0020884391124913098, algo.policy.std: 4.41967886067049, baseline.value: 81.06368762881397}
  run_dirs: [trial_0033/seed=0, trial_0033/seed=1, trial_0033/seed=2]
- number: 34
  state: pruned
  value: 55.84
  params: {algo.lr: 0.008125168933526612, algo.policy.std: 3.040662570593619, baseline.value: 27.052667790075095}
  run_dirs: [trial_0034/seed=0, trial_0034/seed=1, trial_0034/seed=2]
- number: 35
  state: pruned
  value: 99.91
  params: {algo.lr: 0.009160200188715205, algo.policy.std: 3.8922200236228415, baseline.value: 29.17805897840089}
  run_dirs: [trial_0035/seed=0, trial_0035/seed=1, trial_0035/seed=2]
- number: 36
  state: pruned
  value: 83.26
  params: {algo.lr: 0.015088638259862777, algo.policy.std: 4.039444226465492, baseline.value: 57.97924814715261}
  run_dirs: [trial_0036/seed=0, trial_0036/seed=1, trial_0036/seed=2]
- number: 37
  state: pruned
  value: 55.18
  params: {algo.lr: 0.010809184016043558, algo.policy.std: 3.3788494028299487, baseline.value: 64.6979600745143}
  run_dirs: [trial_0037/seed=0, trial_0037/seed=1, trial_0037/seed=2]
- number: 38
  state: pruned
  value: 69.0
  params: {algo.lr: 0.0021319149867457614, algo.policy.std: 3.884145834202729, baseline.value: 43.324656165872526}
  run_dirs: [trial_0038/seed=0, trial_0038/seed=1, trial_0038/seed=2]
- number: 39
  state: pruned
  value: 70.11
  params: {algo.lr: 0.001460966339088389, algo.policy.std: 2.6069949178605922, baseline.value: 57.075945336727216}
  run_dirs: [trial_0039/seed=0, trial_0039/seed=1, trial_0039/seed=2]
