"""The tests that run in `make test-long`, not `make test` (marker `long`, set by conftest.py):
each is minutes of a whole study or of repeated runs, and each check it makes has a quicker
relative in `make test` or is about the workflow rather than the models. docs/validation/test-time.md
lists them with that relative; tests/test_long_tests.py checks that the list and the page agree."""

LONG_TESTS = {
    # the tiny Snakemake study killed and resumed, then read as a whole study (one fixture)
    "test_workflow.py::test_tiny_killed_and_resumed",
    "test_workflow.py::test_tiny_end_to_end",
    # installs snakemake and its SLURM plugin into a venv of their own, then plans the default study
    "test_workflow.py::test_slurm_profile_parses",
    # YADE's --continue (reuse a finished run, restart a changed one)
    "test_yade_chute_resume.py::test_continue_resumes_the_same_run_and_restarts_a_changed_one",
    "test_yade_chute_resume.py::test_continue_restarts_when_the_init_file_was_remade",
    "test_yade_chute_resume.py::test_continue_takes_the_same_init_file_however_spelled",
    # edchute's until-steady protocol on a whole run to its second window
    "test_edchute_protocol.py::test_a_window_that_fails_its_check_is_dropped",
    # edchute's collapse on the default base, until its event rate exceeds the limit (millions of events)
    "test_edchute.py::test_collapse_by_the_event_rate_stops_with_valid_file",
    # nine 130-unit LAMMPS chutes, one of them on two MPI ranks
    "test_lammps_ranks.py::test_one_and_two_ranks_give_the_same_profiles",
}
