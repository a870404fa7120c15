# libFuzzer targets (README, Development): built only with -Dfuzz=true, by clang, in a build whose
# library carries -fsanitize=fuzzer-no-link (coverage) beside ASan/UBSan; `./do fuzz` sets that up
# in build-fuzz/. make_seeds writes each target's seeds with the engine's own writers.
if not get_option('fuzz')
  subdir_done()
endif
if cc.get_id() != 'clang'
  error('-Dfuzz=true needs clang (CC=clang CXX=clang++); ./do fuzz configures build-fuzz/ so')
endif

fuzz_targets = ['npy', 'image', 'mesh', 'manifest', 'cands', 'pg', 'checkpoint']
foreach t : fuzz_targets
  executable('fuzz_' + t, 'fuzz_' + t + '.c', dependencies: libcoh_internal_dep,
             link_args: ['-fsanitize=fuzzer'])
endforeach
executable('make_seeds', 'make_seeds.c', dependencies: libcoh_internal_dep)
