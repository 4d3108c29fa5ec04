"""The motion database: store, frame states, binary tree, transition graphs.

``MotionStore``       persistent clips, groups and built indexes in one SQLite file
``frame_states``      positions + velocities of every frame, z-scored per block
``MotionTree``        hierarchical binary clustering of frame states (Yamane et al. 2011)
``TransitionGraphs``  one sparse node-transition matrix per tree level
``build_index``       frame states -> tree -> graphs -> saved in the store, in one call
``find_partial_paths`` search between a start and a goal, climbing to coarser levels (Denisa & Ude)
``min_jerk_join``     jerk-minimal joining of partial paths (sparse equality-constrained QP)
``synthesize``        start, goal -> new trajectory, its DMP and a report
``SymbolicPlanner``   the discrete face: nodes of a level as symbols, plans and movements
``export_lerobot``    a store as a LeRobot v3.0 data set (Parquet), ``import_lerobot`` back
``dask_client``       a Dask client for ``build_index(executor=...)``; ``map_ordered``
``LocalPostgres``     a throw-away local PostgreSQL server for ``MotionStore(url)``
``fit_clips``         one primitive per stored clip, here or on an executor
"""

from .batch_fit import fit_clips
from .executors import dask_client, map_ordered
from .graphs import TransitionGraphs
from .join import JoinQP, JoinResult, Timeline, jerk_cost, linear_join, min_jerk_join
from .lerobot import LeRobotExport, export_lerobot, import_lerobot
from .pgserver import LocalPostgres
from .planning import Plan, SymbolicPlanner
from .search import SearchIndex, SearchResult, edge_costs, find_partial_paths
from .states import FrameStates, StateScaler, build_index, frame_states, store_frame_states
from .store import ClipInfo, GroupInfo, MotionStore, StoredIndex
from .synthesize import (SMOOTHING_FRACTION, SynthesisReport, as_search_index, clip_duration,
                         join_nodes, node_durations, node_timeline, peak_jerk, synthesize,
                         transit_times, velocity_times)
from .tree import SUGGESTED_MIXED_SPREAD, MotionTree

__all__ = [
    "SMOOTHING_FRACTION",
    "SUGGESTED_MIXED_SPREAD",
    "ClipInfo",
    "FrameStates",
    "GroupInfo",
    "MotionStore",
    "MotionTree",
    "StateScaler",
    "StoredIndex",
    "TransitionGraphs",
    "build_index",
    "frame_states",
    "JoinQP",
    "JoinResult",
    "Timeline",
    "jerk_cost",
    "linear_join",
    "min_jerk_join",
    "Plan",
    "SymbolicPlanner",
    "SearchIndex",
    "SearchResult",
    "edge_costs",
    "find_partial_paths",
    "SynthesisReport",
    "as_search_index",
    "clip_duration",
    "join_nodes",
    "node_durations",
    "node_timeline",
    "peak_jerk",
    "synthesize",
    "transit_times",
    "velocity_times",
    "store_frame_states",
    "LeRobotExport",
    "export_lerobot",
    "import_lerobot",
    "LocalPostgres",
    "dask_client",
    "map_ordered",
    "fit_clips",
]
