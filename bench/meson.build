# Benchmark programs: engine vs cpu-ref (and peers, as modules bring them); `./do bench` runs all.
executable('bench_operator', 'bench_operator.c', dependencies: [libcoh_dep, m_dep])
