find_package(GTest REQUIRED)
include(GoogleTest)

# Unit and validation tests of core and continuum, one process (single rank).
add_executable(granwave_tests
  test_main.cpp test_case.cpp test_dispersion.cpp test_profile_io.cpp test_mode_projection.cpp
  test_continuum_solvers.cpp test_fit.cpp test_dem.cpp test_dem_run.cpp test_team.cpp test_fitting.cpp test_fuzz.cpp test_study.cpp
  test_ensemble.cpp test_dispersion_map.cpp test_study_results.cpp
  ${CMAKE_SOURCE_DIR}/apps/fitting.cpp ${CMAKE_SOURCE_DIR}/apps/study_results.cpp)
target_link_libraries(granwave_tests PRIVATE granwave::core granwave::continuum granwave::fit granwave::dem granwave_warnings
  GTest::gtest nlohmann_json::nlohmann_json)
target_compile_definitions(granwave_tests PRIVATE GRANWAVE_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
# test_team.cpp: the engine's team; test_fitting.cpp: the fits of apps/ as typed results
target_include_directories(granwave_tests PRIVATE ${CMAKE_SOURCE_DIR}/dem/src ${CMAKE_SOURCE_DIR}/apps)
# Tests labelled "validation" are long; the default preset leaves them out.
gtest_discover_tests(granwave_tests DISCOVERY_TIMEOUT 60
  TEST_FILTER "-*Validation*" PROPERTIES LABELS "unit" TIMEOUT 300)  # a deadlock fails, not hangs
gtest_discover_tests(granwave_tests DISCOVERY_TIMEOUT 60 TEST_PREFIX "validation."
  TEST_FILTER "*Validation*" PROPERTIES LABELS "validation")

# 1 vs 2 MPI ranks: one binary started under mpiexec compares a world solve with a self solve.
add_executable(granwave_mpi_tests test_mpi_ranks.cpp)
target_link_libraries(granwave_mpi_tests PRIVATE granwave::core granwave::continuum MPI::MPI_CXX
  granwave_warnings GTest::gtest)
add_test(NAME mpi.two_ranks_match_one
  COMMAND ${MPIEXEC_EXECUTABLE} --allow-run-as-root --oversubscribe ${MPIEXEC_NUMPROC_FLAG} 2
          $<TARGET_FILE:granwave_mpi_tests>)
set_tests_properties(mpi.two_ranks_match_one PROPERTIES LABELS "mpi" TIMEOUT 300)

# The command line: exit codes, messages and files, run as a user would.
# A full disk (a small tmpfs; skipped where none can be mounted).
add_test(NAME cli.disk_full
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/disk_full_test.sh $<TARGET_FILE:granwave> ${CMAKE_SOURCE_DIR})
set_tests_properties(cli.disk_full PROPERTIES LABELS "cli" TIMEOUT 300 SKIP_RETURN_CODE 77)

add_test(NAME cli.end_to_end
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli_test.sh $<TARGET_FILE:granwave> ${CMAKE_SOURCE_DIR})
set_tests_properties(cli.end_to_end PROPERTIES LABELS "cli" TIMEOUT 300)

# DEM checkpoints: kill -9 and SIGINT, then --resume, bitwise against an uninterrupted run.
add_test(NAME dem.resume_bitwise
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/resume_test.sh $<TARGET_FILE:granwave> ${CMAKE_SOURCE_DIR})
set_tests_properties(dem.resume_bitwise PROPERTIES LABELS "cli" TIMEOUT 300)

# Opt-in: LAMMPS (Debian's lammps) on the shared packing against the engine. ctest -L lammps
add_executable(granwave_lammps_tests test_lammps_crosscheck.cpp)
target_link_libraries(granwave_lammps_tests PRIVATE granwave::dem GTest::gtest GTest::gtest_main)
target_compile_definitions(granwave_lammps_tests PRIVATE GRANWAVE_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
add_test(NAME lammps.driven_energies COMMAND granwave_lammps_tests)
set_tests_properties(lammps.driven_energies PROPERTIES LABELS "lammps" TIMEOUT 600)
# Opt-in too: the side-by-side benchmark program runs both codes and records both (one pair of
# one-worker runs at 10,000 disks, and where there is another CPU granwave's one thread on it and
# two one-thread runs at once; ~14 s).
if(GRANWAVE_BUILD_BENCHMARKS)
  add_test(NAME lammps.bench_vs_lammps_records_both
    COMMAND bash -c "out=$(mktemp) && trap 'rm -f $out' EXIT && \
$<TARGET_FILE:bench_vs_lammps> --reps 1 '--benchmark_filter=N:10000/workers:1/|^granwave_pair/N:10000/' \
  --benchmark_out=$out --benchmark_out_format=json > /dev/null && \
python3 -c \"import json,sys; b=json.load(open(sys.argv[1]))['benchmarks']; \
import os,shutil; codes=sorted(x['run_name'].split('/')[0] for x in b if x.get('particle_steps_per_s', 0) > 1e6 and not x.get('error_occurred')); \
want=sorted(['granwave','lammps'] + (['granwave_other_cpu','granwave_pair'] if len(os.sched_getaffinity(0)) > 1 and shutil.which('taskset') else [])); \
sys.exit(0 if codes == want else 'expected the runs %s, got %s' % (want, codes))\" $out"
    WORKING_DIRECTORY ${CMAKE_SOURCE_DIR})
  set_tests_properties(lammps.bench_vs_lammps_records_both PROPERTIES LABELS "lammps" TIMEOUT 300)
  # The machine probe (bench/vcpu_probe.cpp, ~1 s here): every loop's rates, positive, for every
  # CPU alone and at once, and its bad input refused with exit 2.
  add_test(NAME bench.vcpu_probe
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/vcpu_probe_test.sh $<TARGET_FILE:vcpu_probe>)
  set_tests_properties(bench.vcpu_probe PROPERTIES LABELS "bench" TIMEOUT 120)
endif()

# Opt-in: the quick case end to end (prepare, dem, analyse, fit) in under 3 minutes.
add_test(NAME validation.quick_case
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/quick_case.sh $<TARGET_FILE:granwave> ${CMAKE_SOURCE_DIR})
set_tests_properties(validation.quick_case PROPERTIES LABELS "validation" TIMEOUT 600)

# granwave run / report end to end on a tiny case (seconds): files, figures, the continuum loop.
add_test(NAME cli.run_end_to_end
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/run_test.sh $<TARGET_FILE:granwave> ${CMAKE_SOURCE_DIR})
set_tests_properties(cli.run_end_to_end PROPERTIES LABELS "cli" TIMEOUT 900)

# A real scheduler: Slurm's daemons started by the test run the docs' job-array script on a
# tiny study, and granwave report gathers it (under a minute here; skipped without slurm-wlm).
add_test(NAME cli.slurm_array
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/slurm_test.sh $<TARGET_FILE:granwave> ${CMAKE_SOURCE_DIR})
set_tests_properties(cli.slurm_array PROPERTIES LABELS "slurm" TIMEOUT 300 SKIP_RETURN_CODE 77)

# bench/relax_study.sh on the tiny case (seconds): its table, one compression and one relaxation
# trajectory per study, bad input (exit 2) and interruption leaving nothing behind.
add_test(NAME cli.relax_study
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/relax_study_test.sh $<TARGET_FILE:granwave> ${CMAKE_SOURCE_DIR})
set_tests_properties(cli.relax_study PROPERTIES LABELS "cli" TIMEOUT 300)

# bench/prep_study.sh on the tiny case (seconds): its table and comparison recomputed from the
# preparations, each variant's keys, bad input (exit 2) and interruption leaving nothing behind.
add_test(NAME cli.prep_study
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/prep_study_test.sh $<TARGET_FILE:granwave> ${CMAKE_SOURCE_DIR})
set_tests_properties(cli.prep_study PROPERTIES LABELS "cli" TIMEOUT 300)

# examples/own_fields.py (seconds): a fields file from another program (Python netCDF4, the
# exact damped plane wave on particles, coarse-grained) analysed and fitted back to its c and D.
add_test(NAME cli.own_fields
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/own_fields_test.sh $<TARGET_FILE:granwave> ${CMAKE_SOURCE_DIR})
set_tests_properties(cli.own_fields PROPERTIES LABELS "cli" TIMEOUT 120)

# dem.engine = "lammps" (seconds): where the build found liblammps-dev (install-deps installs it).
if(LAMMPS_FOUND)
  add_test(NAME engine.lammps
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/lammps_engine_test.sh $<TARGET_FILE:granwave> ${CMAKE_SOURCE_DIR} ${MPIEXEC_EXECUTABLE})
  set_tests_properties(engine.lammps PROPERTIES LABELS "engine" TIMEOUT 900)
  # system.dimension = 3 (about a minute): a tiny slab through LAMMPS.
  add_test(NAME engine.lammps_3d
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/lammps3d_test.sh $<TARGET_FILE:granwave> ${CMAKE_SOURCE_DIR} ${MPIEXEC_EXECUTABLE})
  set_tests_properties(engine.lammps_3d PROPERTIES LABELS "engine" TIMEOUT 900)
endif()

# granwave coarse-grain (seconds): dumps with a known wave, gzip, bad input, and the dump of a
# granwave run (also resumed) against that run's own fields.
add_test(NAME cli.coarse_grain
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/coarse_grain_test.sh $<TARGET_FILE:granwave> ${CMAKE_SOURCE_DIR})
set_tests_properties(cli.coarse_grain PROPERTIES LABELS "cli" TIMEOUT 180)

# cmake --install to a scratch prefix, moved, and the quick case run from it with its report
# (about a minute); the man page and the bash completion.
add_test(NAME cli.install
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/install_test.sh ${CMAKE_BINARY_DIR} ${CMAKE_SOURCE_DIR})
set_tests_properties(cli.install PROPERTIES LABELS "cli" TIMEOUT 600)

# A run's files as other tools read them (seconds): every NetCDF output with xarray, pint and
# UDUNITS; the snapshots and their .pvd collection with VTK's reader.
add_test(NAME cli.other_tools
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/other_tools_test.sh $<TARGET_FILE:granwave> ${CMAKE_SOURCE_DIR})
set_tests_properties(cli.other_tools PROPERTIES LABELS "cli" TIMEOUT 120)

# bench/waited.sh (under a second): a TERM or INT to a bench script stops what it waits for and
# that command's own children (a benchmark's LAMMPS run, /usr/bin/time's granwave).
add_test(NAME bench.waited
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/waited_test.sh ${CMAKE_SOURCE_DIR})
set_tests_properties(bench.waited PROPERTIES LABELS "bench" TIMEOUT 60)

# bench/fit_weighting_mc.py (seconds): --fields reads a made file's known noise anisotropy;
# the Monte Carlo's frame-invariant weightings are (SciPy only: skipped without it, and says so).
add_test(NAME bench.fit_weighting
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/fit_weighting_test.sh ${CMAKE_SOURCE_DIR})
set_tests_properties(bench.fit_weighting PROPERTIES LABELS "bench" TIMEOUT 120)

# The speed tables of README.md and docs/results.md are those of the recorded runs
# (bench/results/dem-vs-lammps-*.csv, bench/speed_table.py; letter-fig3-run-*/, bench/letter_table.py).
add_test(NAME docs.speed_tables_current
  COMMAND bash -c "python3 bench/speed_table.py --check bench/results/dem-vs-lammps/README.md && python3 bench/speed_table.py --last 1 --check docs/results.md && python3 bench/speed_table.py --last 4 --check README.md && python3 bench/letter_table.py --check bench/results/letter-fig3-runs/README.md && python3 bench/letter_table.py --last 1 --check docs/results.md"
  WORKING_DIRECTORY ${CMAKE_SOURCE_DIR})
set_tests_properties(docs.speed_tables_current PROPERTIES LABELS "docs" TIMEOUT 60)
