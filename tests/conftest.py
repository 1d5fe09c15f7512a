"""Fixtures shared by the service tests (a seed scene, one server per module, its client), and
the quick run's ``slow`` marker.

The quick run, for the edit-test loop: ``python -m pytest -m "not slow" --hypothesis-profile=quick``
(the profile: tests/quick.py). The tests marked ``slow`` are those ``SLOW`` names below, kept
here rather than as marks in their files so that the list is one place to read and keep (a
name left here by a rename is an error), and a new test is in the quick run until measured slow.
"""

from __future__ import annotations

import json
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest
import quick  # noqa: F401 (registers the hypothesis profile "quick")
from service_helpers import SEED_SCENE, ServiceProcess, free_port

#: The tests left out of ``pytest -m "not slow"``, by file: test functions (every parameter of
#: one), or "*" for a whole file. Chosen from ``pytest --durations=0`` on the 2-core machine:
#: each takes seconds (a server, a subprocess or a browser of its own, a large random run),
#: and every module of frametree is still run by the tests left in.
SLOW: dict[str, tuple[str, ...]] = {
    "test_bench_smoke.py": ("*",),  # the benchmark end to end, twice
    "test_break_mirror.py": ("*",),  # a server each
    "test_break_packed.py": (
        "test_empty_stacks_of_an_unknown_frame_are_refused_as_in_json",
    ),
    "test_cli.py": (
        "test_tree_of_a_200000_deep_chain_is_linear_in_output",
        "test_set_flag_values_cannot_inject_keys",
        "test_set_on_a_missing_file_creates_a_scene_file",
        "test_rm_root_reparent_says_which_children_lost_their_pose",
        "test_serve_on_a_busy_port_exits_5_without_a_traceback",
        "test_set_a_new_frame_needs_a_parent",
        "test_rm_with_children_delete_says_how_many_went",
        "test_rm_refuses_with_children_then_deletes",
    ),
    "test_cli_velocity.py": (
        "test_where_velocity_text_and_json",
        "test_sample_velocity_csv_and_json",
    ),
    "test_concurrent_writers.py": ("*",),  # writers racing for seconds
    "test_mirror_joints.py": (
        "test_a_mirror_swings_the_long_way_as_the_service_does",
        "test_a_mirror_follows_keyframes_edited_in_the_file",
        "test_static_joints_moved_or_edited_reach_the_mirror_as_joints",
        "test_a_moving_joints_event_has_the_mirror_read_the_snapshot",
    ),
    "test_mirror_velocity.py": ("*",),  # a server
    "test_moving_batch.py": (
        "test_poses_at_many_times_are_one_stack_per_frame_matching_matrices",
    ),
    "test_moving_cli.py": (
        "test_where_at_a_time_and_its_json_stamp",
        "test_sample_as_csv_json_and_text",
    ),
    "test_moving_cli_edit.py": (
        "test_a_keyframe_edit_on_the_wrong_kind_of_frame_is_refused_leaving_the_file",
        "test_flags_that_cannot_go_together_are_usage_errors",
        "test_moving_and_static_turn_a_frame_on_purpose_and_a_new_frame_can_start_moving",
        "test_interpolation_is_chosen_when_a_frame_starts_moving_and_kept_after",
    ),
    "test_moving_sclerp.py": (
        "test_sclerp_matches_the_matrix_power_slerp_and_interpolate",
    ),
    "test_plot.py": (
        "test_cli_gives_the_same_bytes_for_the_same_scene",
        "test_ten_thousand_frames_thin_their_labels",
    ),
    "test_plot_meshes.py": (  # an interpreter each, without trimesh or pycollada
        "test_without_trimesh_meshes_are_left_out_with_one_warning",
        "test_without_pycollada_a_collada_mesh_is_a_warning_naming_it",
    ),
    "test_readme.py": ("*",),  # every README example in a fresh interpreter or shell
    "test_scene_errors.py": (
        "test_deep_nesting_is_a_located_problem_not_a_crash",
        "test_the_nesting_check_costs_little_next_to_a_load",
    ),
    "test_scene_fast_scenes.py": (
        "test_numbers_in_every_spelling_and_place",
        "test_rotation_forms",
    ),
    "test_scene_save.py": (
        "test_random_edit_sequences_keep_untouched_text_and_offsets",
    ),
    "test_service_durability.py": ("*",),  # a server each, some killed and restarted
    "test_service_foxglove.py": (
        "test_foxglove_sees_the_frames_and_their_changes",  # the module's server starts (8 s on 2 cores)
        "test_serve_foxglove_refuses_what_it_cannot_do",  # two servers start, one refused
        "test_foxglove_gets_the_scene_and_its_changes",  # a server of its own (5 to 9 s on 2 cores)
    ),
    "test_service_rerun.py": (  # a server and a rerun relay each (5 to 12 s on 2 cores)
        "test_the_viewer_gets_the_tree_its_changes_and_samples",
        "test_no_viewer_never_stops_the_service",
        "test_deletes_reloads_and_stamps_from_zero",
        "test_a_viewer_that_goes_away_and_comes_back",
        "test_the_viewer_gets_the_geometry_and_loses_a_deleted_frames",
    ),
    "test_service_guard.py": (
        "test_token_guards_writes_and_leaves_reads_open",
        "test_token_reads_guards_reads_too_and_the_token_may_come_from_the_environment",
        "test_warns_when_binding_beyond_loopback_without_a_token",
        "test_allow_host_adds_names_and_star_allows_any",
        "test_token_reads_hides_health_details_and_guards_the_spec",
        "test_connections_holding_partial_headers_do_not_stall_the_service",
        "test_a_kept_alive_connection_that_stalls_in_its_next_headers_is_closed",  # the 10 s header deadline
        "test_a_flood_of_the_same_bad_request_is_logged_once",
        "test_a_broken_scene_fails_fast_with_its_line",
        "test_an_empty_token_is_a_usage_error",
        "test_token_reads_without_a_token_is_refused",
    ),
    "test_service_ingest_honest.py": (
        "test_accepted_is_what_the_snapshot_holds_on_random_batches",
        "test_a_batch_that_would_push_its_own_samples_out_is_refused",
        "test_a_first_batch_longer_than_the_window_is_refused_whole",
        "test_an_empty_stack_of_a_live_frame_is_0_accepted_no_change_no_event",
        "test_the_client_sends_an_empty_stack_and_says_0",
    ),
    "test_service_live.py": (
        "test_outside_edit_is_reloaded_when_valid",
        "test_invalid_outside_edit_keeps_the_last_good_tree",
        "test_a_big_change_is_one_bulk_event_and_the_stream_goes_on",
    ),
    "test_service_packed.py": (
        "test_a_mirror_following_1e5_packed_samples_answers_as_the_service",
        "test_a_large_packed_batch_is_taken_whole",
        "test_client_add_samples_packs_stacks_and_agrees_with_the_per_sample_form",
        "test_a_non_unit_dual_quaternion_is_taken_as_the_json_stack_takes_it",
        "test_the_zero_quaternion_gets_the_json_stacks_message",
        "test_events_carry_the_samples_in_either_form",
        "test_the_packed_snapshot_is_the_json_snapshot",
        "test_a_packed_batch_holds_what_was_sent_and_interpolates_like_an_oracle",
    ),
    "test_service_samples.py": (
        "test_a_mirror_follows_1e5_samples_and_answers_as_the_service",
        "test_a_mirror_resumes_across_a_service_restart",
        "test_a_batch_declares_and_adds_then_queries_interpolate_like_an_oracle",
        "test_the_stacked_form_is_the_per_sample_form",
        "test_samples_stay_in_memory_and_the_file_keeps_its_frames",
        "test_the_history_window_is_kept_under_load",
        "test_queries_during_ingest_see_whole_batches",
        "test_events_resume_by_last_event_id_without_loss_or_repeat",
        "test_a_reader_that_never_reads_does_not_stall_writers",
        "test_serve_refuses_a_history_that_is_not_a_positive_time",
    ),
    "test_service_velocity.py": ("*",),  # a server
    "test_tree_random.py": (
        "test_every_pair_of_a_random_tree_matches_the_matrix_oracle",
        "test_edits_deep_in_a_cached_subtree",
        "test_random_edits_keep_the_tree_and_the_oracle_in_agreement",
    ),
    "test_uncertainty.py": (
        "test_pose_covariance_matches_monte_carlo",  # 10^5 poses drawn per chain
    ),
    "test_viewer.py": (
        "test_token_guards_the_snapshot_not_the_page",
        "test_snapshot_gives_moving_frames_their_time_range",
    ),
    "test_zenoh.py": (
        "test_serve_zenoh_bridges_both_ways",
        "test_serve_zenoh_publishes_the_file_keyframes",
        "test_a_big_message_of_samples_reaches_the_followers",  # 300 000 samples a message
        "test_serve_zenoh_takes_a_big_message_and_logs_one_beyond_post_samples_limits",
        "test_serve_zenoh_publishes_static_live_frames_as_static_frames",
    ),
    # measured in the quick run at 10:50 on 2026-12-22 (it took 3:28, over its 3 minutes):
    "test_typing.py": ("*",),  # mypy --strict, 7 s
    "test_docs_site.py": ("*",),  # the whole site built strict
    "test_bench_wait.py": ("*",),  # the wait bench end to end
    "test_service_big_reads.py": ("*",),  # 5000-frame /poses and 100 000-sample snapshots
    "test_wait.py": ("test_many_waiting_requests_add_no_service_thread",),
    "test_ros2_mirror.py": ("test_the_command_line_reads_a_domain",),
    "test_ros2_e2e.py": (  # a service, a router and one or two node processes each, 6 to 9 s
        "test_serve_bridges_a_service_and_a_ros_node_both_ways",
        "test_serve_bridges_two_namespaced_robots_with_the_same_link_names",
    ),
    "test_cli_live.py": ("test_monitor_once_shows_rate_delay_samples_and_publisher",),  # a publisher for seconds
    "test_live_reset.py": ("test_serve_jump_back_resets_a_restarted_clock_with_an_event",),
    "test_scene_fast.py": ("test_fast_and_careful_paths_agree_on_odd_characters",),
    "test_formats_ros_defects.py": ("test_tf_json_round_trip_keeps_every_stamp",),
    "test_cli_grammar.py": (  # each runs the command several times (the rest of the file stays quick)
        "test_where_joint_poses_one_query_and_leaves_the_file",
        "test_a_new_user_poses_a_panda_from_the_cli",
        "test_init_then_set_builds_a_scene_from_nothing",
    ),
    "test_scene_include_edits.py": ("test_the_cli_refuses_set_and_rm_of_included_frames_and_overrides_joints",),
    "test_viewer_meshes.py": (  # two services each, 5 to 7 s (the browser ones: by their fixture)
        "test_package_meshes_are_found_in_the_package_path",
        "test_a_package_mesh_not_found_is_a_404_naming_it_and_the_folders",
    ),
}

#: Fixtures that make a test slow, whatever its name: a Chromium driven by selenium.
SLOW_FIXTURES = ("browser",)


@pytest.fixture
def scene(tmp_path: Path) -> Path:
    """A fresh copy of the seed scene in a temporary folder."""
    path = tmp_path / "scene.yaml"
    path.write_text(SEED_SCENE)
    return path


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory):
    """One service for the whole module, over its own copy of the seed scene."""
    path = tmp_path_factory.mktemp("service") / "scene.yaml"
    path.write_text(SEED_SCENE)
    with ServiceProcess(path) as proc:
        yield proc


@pytest.fixture(scope="module")
def http(server: ServiceProcess):
    """An httpx client of the module's service."""
    with httpx.Client(base_url=server.url, timeout=30) as client:
        yield client


@pytest.hookimpl(tryfirst=True)  # before -m deselects
def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """Mark ``slow`` what ``SLOW`` names or uses ``SLOW_FIXTURES``; refuse a name in ``SLOW``
    that its file no longer has."""
    modules = {}
    for item in items:
        file = item.path.name
        names = SLOW.get(file, ())
        if "*" in names or getattr(item, "originalname", item.name) in names \
                or any(f in SLOW_FIXTURES for f in getattr(item, "fixturenames", ())):
            item.add_marker(pytest.mark.slow)
        if names and isinstance(item, pytest.Function):
            modules[file] = item.module
    stale = [f"{file}::{name}" for file, module in modules.items() for name in SLOW[file]
             if name != "*" and not hasattr(module, name)]
    if stale:
        raise pytest.UsageError(f"tests/conftest.py SLOW names tests that are not there: {', '.join(stale)}")


@pytest.fixture
def router() -> Iterator[str]:
    """A zenoh router configured as rmw_zenohd is (its default configuration), on a free loopback port."""
    zenoh = pytest.importorskip("zenoh")
    from ros2_helpers import ROUTER_CONFIG

    cfg = zenoh.Config.from_file(str(ROUTER_CONFIG))
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    cfg.insert_json5("listen/endpoints", json.dumps([endpoint]))
    session = zenoh.open(cfg)
    yield endpoint
    session.close()
