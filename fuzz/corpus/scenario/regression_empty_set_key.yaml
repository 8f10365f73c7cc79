name: s
base: {motion: {kind:n_s: 20}}
set: {!eading_model:tude, step: 20}
seeds: 2
