//! A whole sector in one request: split the traffic into independent clusters, solve them
//! with the anytime driver ([`crate::anytime`]) in order of urgency under the one budget, and
//! stream whole-sector advisories through the caller's [`Sink`] from the first resolved
//! cluster on.
//!
//! **What it may not touch.** An aircraft in no conflict is never moved: it flies its
//! nominal trajectory (the one it flies as locked traffic: its route at its exit speed, or
//! its heading held) and gets no orders. The module does no I/O, spawns nothing but scoped
//! threads, and reads the clock only through [`Budget`]; it calls the anytime driver and
//! never its internals.
//!
//! **How the split stays safe.** The conflicts are the pairs whose nominal trajectories the
//! exact 3-D check ([`Separation`], at the solver's minima) finds in loss; conflicting
//! aircraft are joined into clusters. A cluster's manoeuvrable aircraft (its *movers*) must
//! stay separated from everybody, and three arguments cover everybody:
//! - *inside its instance*: the cluster is solved as one conflict holding its members and,
//!   locked on their nominal trajectories, its *neighbours*: every other aircraft (not
//!   manoeuvring in another cluster) whose nominal trajectory can come within the minimum of
//!   where a member can be (its reach and its corridor). The search separates the members
//!   from them exactly.
//! - *aircraft out of reach*: separated by the reach bound or the corridor below, whatever
//!   the member flies.
//! - *other clusters' movers*: separated by their corridors (below); two clusters whose
//!   movers' corridors would have to be narrower than [`CORRIDOR_MIN_NM`] are merged into one.
//!
//! **The reach bound** ([`Reach`]). Every trajectory the generator keeps for a manoeuvrable
//! aircraft, at any discretisation (so on every rung of any ladder), starts at its position
//! `S`, flies over the ground no faster than `v` (the largest of its maximum, current and exit
//! true airspeeds, plus the strongest wind of any layer: orders, the direct-to-route and the
//! due-time speed-up all stay within the envelope), passes exactly through its exit `E` at
//! some time `T` no later than its due time (a later arrival is illegal), and goes on
//! straight past it at no more than `v`. Hence at every time `t`:
//! - `|M(t) - S| <= v t`;
//! - `|M(t) - E| <= v (T - t) <= v (due - t)` before the exit, and `|M(t) - E| <=
//!   v (t - T) <= v (t - |E - S| / v)` after it: `|M(t) - E| <= v max(due - t, t - |E - S| / v)`.
//!
//! The region is the intersection of the two discs. It does not depend on the turn limit
//! (40° per order), the speed steps or the resolution period: it only needs legality. It is
//! not loose either: with one 40° turn at `t = 0` held for the resolution period (60 % of
//! the route time) and a direct to the exit, an aircraft on a 150 NM route is 58 NM off its
//! nominal track, inside the 72 NM the 25 % due-time allowance gives the region. The bound
//! is checked over the whole horizon of every pair (`0` to the latest due time or nominal
//! exit) on a grid of [`REACH_STEP_S`]: a disc's radius and an aircraft grow or move by at
//! most `v` per second, so a gap of `sep + (v_a + v_b) * step` at a grid time keeps `sep`
//! until the next one; separation also keeps both aircraft's buffers (`Leg::buffer_nm`, the
//! room for late orders and arc turns), which the generator caps at [`MAX_PLAN_BUFFER_NM`]
//! for every trajectory but the nominal one, so the gap adds the two aircraft's caps (or their
//! nominal trajectories' own buffers, when larger). Vertically, every trajectory stays in its
//! aircraft's reachable band (its profile and the levels it may be cleared to), so two
//! aircraft whose bands stay the minimum apart never interact, whatever they fly.
//!
//! **Corridors** ([`Corridor`], issue 20). Merging every two clusters whose reach regions
//! can meet snowballs in dense traffic: on a 200-aircraft airway grid over five levels the
//! reach regions touch everywhere, and the sector became one instance of 78 aircraft. So a
//! mover is instead held to a corridor, as controllers keep one: at each time `t_k = k *
//! REACH_STEP_S` of the grid, its planned position plus the buffer it keeps until
//! `t_(k+1)` (buffers only grow along a trajectory) is within `w_k` of where its nominal
//! trajectory is at `t_k`; the generator drops every trajectory that leaves it, checking
//! the grid times exactly. For two movers `a`, `c` of different clusters, at every grid time
//! at which their discs can meet,
//! `w_a,k + w_c,k <= |N_a(t_k) - N_c(t_k)| - sep - (v_a + v_c) * step`: then at `t_k` their
//! planned positions are at least `sep + (v_a + v_c) * step`
//! plus both buffers apart, and until `t_(k+1)` neither moves more than its `v * step` nor
//! keeps more buffer than was counted, so they keep `sep` (at grid times at which the discs
//! cannot meet, the reach bound separates them). A pair is checked until the later of its
//! two exits, never after the latest due time, which the grid covers. The room is shared
//! equally (at most [`CORRIDOR_MAX_NM`] each); where it is below `2 * CORRIDOR_MIN_NM` at
//! some time, the two clusters are merged instead. A mover with no other cluster in reach has
//! no corridor. A locked aircraft is a neighbour of a mover only when both its discs and its
//! corridor can come within the minimum of it. Vertically, level choices are held to
//! [`CORRIDOR_LEVEL_STEPS`] of the aircraft's rule either way; where a mover's level
//! changes alone would bring it within reach of another cluster's mover closer than their
//! corridors can keep apart, the two clusters are merged while the merged one holds at most
//! [`LEVEL_MERGE_MAX_AIRCRAFT`] aircraft, and past that both movers get no level change. The price: a cluster's optimum is the best plan inside
//! its corridors, and a cluster they leave with no separated plan ends as a best effort
//! (`docs/benchmarks.md` counts them). Every whole-sector advisory is checked here over every
//! pair with a moved aircraft or a member of an unresolved cluster, exactly, and again by the
//! service's independent verify.
//!
//! **The stream.** The clusters are taken in order of urgency: the time their first loss of
//! separation begins on the nominal trajectories. With no more clusters than threads they
//! all run at once (the threads shared out); with more, the threads take them in that order,
//! each first until its first separated plan (or [`FIRST_PLAN_SLICE`]) and, once every
//! cluster has had that first run, again until the deadline (those with no separated plan
//! first). A cluster's best is replaced only by a better one (a later run starts its ladder
//! again). From the first cluster with a separated plan on, whole-sector advisories are
//! pushed, each naming every cluster's state ([`Improvement::clusters`]): while some cluster
//! has no plan, a *partial* advisory carries the resolved clusters' orders, the others fly
//! their nominal trajectories and their losses are listed, so it is never flagged separated;
//! each partial one resolves one more cluster or costs less. Once every cluster has a plan
//! the advisory is *complete*, and is pushed when it is news: a lower total cost, the same
//! one now proven optimal by every cluster, or any change while some cluster only has a best
//! effort. The total is the sum of the clusters' bests, each of which never rises, so among
//! complete advisories it never rises. Pushes are coalesced: while one is being pushed,
//! later improvements wait for the next, so a slow sink never holds up the searches but the
//! pushing thread.
//!
//! A conflict of at most [`SINGLE_CLUSTER_MAX_AIRCRAFT`] aircraft with at most one cluster
//! is solved exactly as before, by [`solve_anytime`] on the whole request.

use std::cmp::Reverse;
use std::collections::VecDeque;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Condvar, Mutex};
use std::time::Duration;

use crate::advisory::{self, Advisory, AircraftAdvisory, MinNm};
use crate::alternatives::Choice;
use crate::anytime::{
    solve_anytime, solve_anytime_choosing, AnytimeConfig, AnytimeResult, ClusterState, ClusterView,
    DriverStop, Improvement, LnsPolicy, Phase, Producer, Progress, RungSolver, Sink,
};
use crate::geometry::PointNm;
use crate::instance::Instance;
use crate::model::{Aircraft, Conflict, Corridor, SeparationMinima};
use crate::search::budget::MemoryAccount;
use crate::search::{Budget, StopReason};
use crate::separation::{self, Separation};
use crate::trajectory::generate::MAX_PLAN_BUFFER_NM;
use crate::trajectory::Discretisation;

/// The most aircraft a request may hold by default: a sector's traffic.
pub const SECTOR_MAX_AIRCRAFT: usize = 200;

/// Up to this many aircraft (the limit before sectors), a conflict with at most one cluster
/// is solved as one instance, exactly as before.
pub const SINGLE_CLUSTER_MAX_AIRCRAFT: usize = 24;

/// The grid of the reach test, seconds: at 2 x 600 kt it adds 1.7 NM to the minimum.
pub const REACH_STEP_S: f64 = 5.0;

/// The discretisation of the nominal trajectories (locked aircraft have one trajectory at
/// every discretisation; this one is the cheapest to build).
const NOMINAL: Discretisation = Discretisation::new(1, 0, 1);

/// Aircraft that are solved together.
#[derive(Debug, Clone, PartialEq)]
pub struct Cluster {
    /// Aircraft in conflict (sector indices, ascending); the manoeuvrable ones may move.
    pub members: Vec<usize>,
    /// Aircraft in no conflict of the cluster, within reach of a manoeuvrable member:
    /// locked on their nominal trajectories in the cluster's instance.
    pub neighbours: Vec<usize>,
    /// When the first of its conflicts begins on the nominal trajectories (the earliest
    /// predicted loss of separation), seconds: its urgency.
    pub first_loss_s: f64,
}

/// The conflicts of a sector's nominal trajectories and the clusters they form.
#[derive(Debug, Clone, PartialEq)]
pub struct Partition {
    /// Pairs in loss of separation on their nominal trajectories, lower index first.
    pub conflicts: Vec<[usize; 2]>,
    /// In order of urgency: the earliest first loss first (ties: the lower first member).
    pub clusters: Vec<Cluster>,
    /// Per aircraft, the widths of the corridor its cluster's instance holds it to, on the
    /// grid of [`REACH_STEP_S`] ([`Corridor`]); `None`: no other cluster's region is in
    /// reach, its reach alone bounds it.
    pub corridor_nm: Vec<Option<Vec<f64>>>,
    /// The horizon every pair is checked to (the latest due time or nominal exit), seconds.
    pub horizon_s: f64,
}

/// Grid times (indices) at which two movers' reach can meet, each with the room their
/// corridors may share then, NM.
type Room = Vec<(usize, f64)>;

/// The narrowest corridor a manoeuvrable aircraft is given, NM: two clusters whose members
/// would need narrower ones to stay apart are merged instead.
pub const CORRIDOR_MIN_NM: f64 = 3.0;

/// The widest corridor a bounded aircraft is given, NM: room for the usual resolutions (a
/// 20 to 30 degree turn for a few minutes, a speed change) with the buffer kept around it.
pub const CORRIDOR_MAX_NM: f64 = 15.0;

/// How many levels of its rule a bounded aircraft may be cleared up or down (its vertical
/// corridor).
pub const CORRIDOR_LEVEL_STEPS: i8 = 1;

/// Two clusters that a level change could join are merged while the merged one holds at
/// most this many aircraft; past it, those aircraft get no level choices instead.
pub const LEVEL_MERGE_MAX_AIRCRAFT: usize = 12;

/// How one cluster ended.
#[derive(Debug, Clone, PartialEq)]
pub struct ClusterOutcome {
    pub cluster: Cluster,
    /// Search threads given to it.
    pub workers: usize,
    pub stop: DriverStop,
    /// Fuel of its members on its best solution, grams (neighbours left out).
    pub members_cost_g: Option<i64>,
    /// Its best is separated (a best effort is not).
    pub separated: bool,
    pub proven_optimal: bool,
    /// Where it stands at the end (its `state`: pending when it never had a plan).
    pub view: ClusterView,
}

/// The result of [`solve_sector_detailed`].
#[derive(Debug, Clone, PartialEq)]
pub struct SectorResult {
    pub result: AnytimeResult,
    /// `None` when the request was solved as one instance (one cluster at most, or no
    /// nominal trajectory to split on).
    pub partition: Option<Partition>,
    /// One per cluster, in the partition's order (empty when solved as one instance).
    pub clusters: Vec<ClusterOutcome>,
}

/// Solves a sector: as [`solve_anytime`] for a conflict of one cluster, cluster by cluster
/// otherwise.
pub fn solve_sector(
    conflict: &Conflict,
    cfg: &AnytimeConfig,
    budget: &Budget,
    sink: &dyn Sink,
) -> AnytimeResult {
    solve_sector_detailed(conflict, cfg, budget, sink).result
}

/// [`solve_sector`], with the partition and each cluster's outcome.
pub fn solve_sector_detailed(
    conflict: &Conflict,
    cfg: &AnytimeConfig,
    budget: &Budget,
    sink: &dyn Sink,
) -> SectorResult {
    solve_sector_choosing(conflict, cfg, &Choice::none(), budget, sink)
}

/// [`solve_sector_detailed`] with the alternatives `choice` asks for, when the request is
/// solved as one instance; a sector split into clusters streams none (a whole-sector
/// alternative would need every cluster's, composed as its advisories are: not done).
pub fn solve_sector_choosing(
    conflict: &Conflict,
    cfg: &AnytimeConfig,
    choice: &Choice,
    budget: &Budget,
    sink: &dyn Sink,
) -> SectorResult {
    let whole = || SectorResult {
        result: solve_anytime_choosing(conflict, cfg, LnsPolicy::default(), choice, budget, sink),
        partition: None,
        clusters: Vec::new(),
    };
    let locked = locked_copy(conflict);
    let nominal = match Instance::generate(&locked, NOMINAL, budget) {
        Ok(instance) => instance,
        Err(r) => return stopped(r),
    };
    // A nominal trajectory that cannot be flown (no exit reached): nothing to split on.
    if nominal.sets().iter().any(|s| s.len() != 1) {
        return whole();
    }
    let (bounded, partition) = partition_of(conflict, &nominal.separation());
    if conflict.aircraft.len() <= SINGLE_CLUSTER_MAX_AIRCRAFT && partition.clusters.len() <= 1 {
        return whole();
    }
    let sector = Sector::new(&bounded, &nominal, &partition, cfg, sink);
    let stops = sector.run(budget);
    sector.finish(partition, stops)
}

/// The result of a solve stopped before it could start (with no solution: a memory stop is
/// the end of what can be done).
fn stopped(reason: StopReason) -> SectorResult {
    let stop = match driver_stop(reason) {
        DriverStop::Exhausted => DriverStop::NoSolution,
        other => other,
    };
    SectorResult {
        result: AnytimeResult {
            stop,
            best: None,
            improvements: 0,
        },
        partition: None,
        clusters: Vec::new(),
    }
}

fn driver_stop(reason: StopReason) -> DriverStop {
    match reason {
        StopReason::Deadline => DriverStop::Deadline,
        StopReason::Cancelled => DriverStop::Cancelled,
        StopReason::Steps => DriverStop::Steps,
        StopReason::Memory => DriverStop::Exhausted,
    }
}

/// The conflict with every aircraft locked: each gets its nominal trajectory only.
fn locked_copy(conflict: &Conflict) -> Conflict {
    let mut locked = conflict.clone();
    for a in &mut locked.aircraft {
        a.manoeuvrable = false;
    }
    locked
}

/// The conflicts and clusters of a sector, from its nominal trajectories (`nominal`: one
/// trajectory per aircraft, at the solver's minima). Stops with the budget.
pub fn partition(conflict: &Conflict, budget: &Budget) -> Result<Option<Partition>, StopReason> {
    let locked = locked_copy(conflict);
    let nominal = Instance::generate(&locked, NOMINAL, budget)?;
    if nominal.sets().iter().any(|s| s.len() != 1) {
        return Ok(None);
    }
    Ok(Some(partition_of(conflict, &nominal.separation()).1))
}

/// The conflict with every aircraft's level choices held to [`CORRIDOR_LEVEL_STEPS`] of
/// its rule either way (the vertical corridor of a sector solved cluster by cluster).
fn bounded_levels(conflict: &Conflict) -> Conflict {
    let mut bounded = conflict.clone();
    for a in &mut bounded.aircraft {
        a.levels.retain(|c| c.steps.abs() <= CORRIDOR_LEVEL_STEPS);
    }
    bounded
}

/// The partition, and the conflict its clusters are solved in: level choices held to the
/// vertical corridor ([`CORRIDOR_LEVEL_STEPS`]); two clusters a level change alone would
/// join are merged while the merged one holds at most [`LEVEL_MERGE_MAX_AIRCRAFT`] aircraft,
/// and past it those movers get no level choices. A merge can still snowball through the
/// corridors (a mover with level choices reaches more of the others), so the movers that
/// were merged by levels into a cluster past the bound lose their level choices and the
/// partition is made again, until no cluster past the bound holds one: each round holds
/// more aircraft, so it ends.
fn partition_of(requested: &Conflict, nominal: &Separation<'_>) -> (Conflict, Partition) {
    let bounded = bounded_levels(requested);
    let (conflicts, first_loss_s) = nominal_conflicts(nominal);
    let mut level_held = vec![false; bounded.aircraft.len()];
    loop {
        let (held, partition, merged_by_levels) =
            partition_holding(&bounded, nominal, &conflicts, &first_loss_s, &level_held);
        let mut more = false;
        for cluster in &partition.clusters {
            if cluster.members.len() <= LEVEL_MERGE_MAX_AIRCRAFT {
                continue;
            }
            for &a in &cluster.members {
                if merged_by_levels[a] && !level_held[a] {
                    level_held[a] = true;
                    more = true;
                }
            }
        }
        if !more {
            return (held, partition);
        }
    }
}

/// The pairs in loss of separation on their nominal trajectories (lower index first), and
/// per aircraft when its first loss begins (infinite: none).
fn nominal_conflicts(nominal: &Separation<'_>) -> (Vec<[usize; 2]>, Vec<f64>) {
    let n = nominal.aircraft();
    let minima = SeparationMinima {
        horizontal_nm: nominal.separation_nm(),
        vertical_ft: nominal.vertical_ft(),
    };
    let mut conflicts = Vec::new();
    let mut first_loss_s = vec![f64::INFINITY; n];
    for i in 0..n {
        for j in (i + 1)..n {
            if nominal.interacts(i, j) && !nominal.compatible(i, 0, j, 0) {
                conflicts.push([i, j]);
                let (a, b) = (nominal.set(i).get(0), nominal.set(j).get(0));
                // The report's scan may miss a loss shorter than its step: then the
                // stretch within a little more than the minimum says when it begins.
                let wider = SeparationMinima {
                    horizontal_nm: minima.horizontal_nm + 0.5,
                    ..minima
                };
                let t_s = [minima, wider]
                    .into_iter()
                    .find_map(|m| separation::losses(a, b, m).first().map(|w| w.from_s))
                    .unwrap_or(0.0);
                first_loss_s[i] = first_loss_s[i].min(t_s);
                first_loss_s[j] = first_loss_s[j].min(t_s);
            }
        }
    }
    (conflicts, first_loss_s)
}

/// One round of [`partition_of`]: the aircraft of `level_held` (and those whose level
/// changes would join two clusters past the bound) get no level choices. Also says which
/// movers were merged by their level choices.
fn partition_holding(
    bounded: &Conflict,
    nominal: &Separation<'_>,
    conflicts: &[[usize; 2]],
    first_loss_s: &[f64],
    level_held: &[bool],
) -> (Conflict, Partition, Vec<bool>) {
    let mut held = bounded.clone();
    for (a, &none) in held.aircraft.iter_mut().zip(level_held) {
        if none {
            a.levels.clear();
        }
    }
    let n = held.aircraft.len();
    let mut sets = UnionFind::new(n);
    let mut in_conflict = vec![false; n];
    for &[i, j] in conflicts {
        sets.union(i, j);
        in_conflict[i] = true;
        in_conflict[j] = true;
    }
    let movers: Vec<usize> = (0..n)
        .filter(|&i| in_conflict[i] && held.aircraft[i].manoeuvrable)
        .collect();
    let merged_by_levels = merge_by_levels(&mut held, nominal, &mut sets, &movers);
    let reach = ReachGrid::new(&held, nominal);
    let corridor_nm = corridors(&reach, &mut sets, &movers);
    let is_mover = |b: usize| in_conflict[b] && held.aircraft[b].manoeuvrable;
    let mut clusters = clusters_of(&mut sets, &in_conflict, first_loss_s);
    for cluster in &mut clusters {
        let own_movers: Vec<usize> = cluster
            .members
            .iter()
            .copied()
            .filter(|&a| is_mover(a))
            .collect();
        cluster.neighbours = (0..n)
            .filter(|&b| !is_mover(b) && !cluster.members.contains(&b))
            .filter(|&b| {
                own_movers
                    .iter()
                    .any(|&a| reach.reaches_nominal(a, b, corridor_nm[a].as_deref()))
            })
            .collect();
    }
    let partition = Partition {
        conflicts: conflicts.to_vec(),
        clusters,
        corridor_nm,
        horizon_s: reach.horizon_s,
    };
    (held, partition, merged_by_levels)
}

/// Two movers of different clusters that only their level choices bring within reach of
/// each other closer than corridors can keep apart: their clusters are merged while the
/// merged one holds at most [`LEVEL_MERGE_MAX_AIRCRAFT`] aircraft (a level change is often
/// the cheapest resolution), and past it both lose their level choices. Returns which movers
/// were merged so.
fn merge_by_levels(
    held: &mut Conflict,
    nominal: &Separation<'_>,
    sets: &mut UnionFind,
    movers: &[usize],
) -> Vec<bool> {
    let n = held.aircraft.len();
    let mut no_levels = vec![false; n];
    let mut merged = vec![false; n];
    let reach = ReachGrid::new(held, nominal);
    for (k, &a) in movers.iter().enumerate() {
        for &c in &movers[k + 1..] {
            let joined_by_levels = sets.find(a) != sets.find(c)
                && !reach.levels_apart(a, c)
                && reach.profiles_apart(a, c);
            if !joined_by_levels
                || reach
                    .horizontal_room_nm(a, c)
                    .iter()
                    .all(|&(_, room_nm)| room_nm >= 2.0 * CORRIDOR_MIN_NM)
            {
                continue;
            }
            if sets.size(a) + sets.size(c) <= LEVEL_MERGE_MAX_AIRCRAFT {
                sets.union(a, c);
                merged[a] = true;
                merged[c] = true;
            } else {
                no_levels[a] = true;
                no_levels[c] = true;
            }
        }
    }
    for (a, &none) in held.aircraft.iter_mut().zip(&no_levels) {
        if none {
            a.levels.clear();
        }
    }
    merged
}

/// Per mover, the widths of its corridor on the reach grid (`None`: no other cluster's
/// mover in reach). Two movers of different clusters whose regions can meet share the room
/// at each grid time; with too little room at some time, their clusters are merged instead.
fn corridors(
    reach: &ReachGrid<'_>,
    sets: &mut UnionFind,
    movers: &[usize],
) -> Vec<Option<Vec<f64>>> {
    let mut apart: Vec<(usize, usize, Room)> = Vec::new();
    for (k, &a) in movers.iter().enumerate() {
        for &c in &movers[k + 1..] {
            if sets.find(a) == sets.find(c) {
                continue;
            }
            let room = reach.corridor_room_nm(a, c);
            if room
                .iter()
                .any(|&(_, room_nm)| room_nm < 2.0 * CORRIDOR_MIN_NM)
            {
                sets.union(a, c);
            } else if !room.is_empty() {
                apart.push((a, c, room));
            }
        }
    }
    let mut corridor_nm: Vec<Option<Vec<f64>>> = vec![None; sets.parent.len()];
    for (a, c, room) in apart {
        if sets.find(a) == sets.find(c) {
            continue;
        }
        for i in [a, c] {
            let widths =
                corridor_nm[i].get_or_insert_with(|| vec![CORRIDOR_MAX_NM; reach.grid_len()]);
            for &(k, room_nm) in &room {
                widths[k] = widths[k].min(room_nm / 2.0);
            }
        }
    }
    corridor_nm
}

/// The clusters of the aircraft in conflict (members ascending, no neighbours yet), in
/// order of urgency: the earliest first loss first (ties: the lower first member).
fn clusters_of(sets: &mut UnionFind, in_conflict: &[bool], first_loss_s: &[f64]) -> Vec<Cluster> {
    let n = in_conflict.len();
    let mut clusters: Vec<Cluster> = Vec::new();
    let mut cluster_of_root = vec![usize::MAX; n];
    for i in (0..n).filter(|&i| in_conflict[i]) {
        let root = sets.find(i);
        if cluster_of_root[root] == usize::MAX {
            cluster_of_root[root] = clusters.len();
            clusters.push(Cluster {
                members: Vec::new(),
                neighbours: Vec::new(),
                first_loss_s: f64::INFINITY,
            });
        }
        let cluster = &mut clusters[cluster_of_root[root]];
        cluster.members.push(i);
        cluster.first_loss_s = cluster.first_loss_s.min(first_loss_s[i]);
    }
    clusters.sort_by(|x, y| {
        x.first_loss_s
            .total_cmp(&y.first_loss_s)
            .then(x.members[0].cmp(&y.members[0]))
    });
    clusters
}

/// Disjoint sets of aircraft.
struct UnionFind {
    parent: Vec<usize>,
    /// Per root, how many aircraft its set holds.
    len: Vec<usize>,
}

impl UnionFind {
    fn new(n: usize) -> Self {
        Self {
            parent: (0..n).collect(),
            len: vec![1; n],
        }
    }

    /// How many aircraft the set of `i` holds.
    fn size(&mut self, i: usize) -> usize {
        let root = self.find(i);
        self.len[root]
    }

    fn find(&mut self, mut i: usize) -> usize {
        while self.parent[i] != i {
            self.parent[i] = self.parent[self.parent[i]];
            i = self.parent[i];
        }
        i
    }

    /// Joins the two sets under the smaller root, so that roots are deterministic.
    fn union(&mut self, i: usize, j: usize) {
        let (a, b) = (self.find(i), self.find(j));
        if a == b {
            return;
        }
        let (lo, hi) = (a.min(b), a.max(b));
        self.parent[hi] = lo;
        self.len[lo] += self.len[hi];
    }
}

/// Where any legal trajectory of a manoeuvrable aircraft can be (see the module doc): within
/// `speed * t` of its start and `speed * max(due - t, t - earliest_exit)` of its exit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reach {
    pub start: PointNm,
    pub exit: PointNm,
    /// The fastest it can go over the ground, NM per second.
    pub speed_nm_per_s: f64,
    pub due_s: f64,
    /// No trajectory reaches the exit earlier: the straight line at `speed`.
    pub earliest_exit_s: f64,
}

impl Reach {
    /// The reach of `ac` in winds no stronger than `strongest_wind_kt`.
    pub fn of(ac: &Aircraft, strongest_wind_kt: f64) -> Self {
        let tas_kt = ac.perf.max_speed_kt.max(ac.speed_kt).max(ac.exit_speed_kt);
        let speed_nm_per_s = (tas_kt + strongest_wind_kt) / 3600.0;
        Self {
            start: ac.start,
            exit: ac.exit,
            speed_nm_per_s,
            due_s: ac.due_s,
            earliest_exit_s: (ac.exit - ac.start).norm() / speed_nm_per_s,
        }
    }

    /// Radius of the disc around the start at `t_s`.
    pub fn from_start_nm(&self, t_s: f64) -> f64 {
        self.speed_nm_per_s * t_s
    }

    /// Radius of the disc around the exit at `t_s`.
    pub fn from_exit_nm(&self, t_s: f64) -> f64 {
        self.speed_nm_per_s * (self.due_s - t_s).max(t_s - self.earliest_exit_s).max(0.0)
    }

    /// The two discs at `t_s`, centre and radius.
    fn discs(&self, t_s: f64) -> [(PointNm, f64); 2] {
        [
            (self.start, self.from_start_nm(t_s)),
            (self.exit, self.from_exit_nm(t_s)),
        ]
    }
}

/// The strongest wind of any layer, kt.
fn strongest_wind_kt(conflict: &Conflict) -> f64 {
    conflict
        .wind
        .layers()
        .iter()
        .map(|l| l.vector_kt().norm())
        .fold(0.0, f64::max)
}

/// The reach test over the sector's horizon: every aircraft's reach and nominal positions on
/// the grid of [`REACH_STEP_S`].
struct ReachGrid<'c> {
    conflict: &'c Conflict,
    reach: Vec<Reach>,
    /// `nominal[i][k]`: aircraft `i` on its nominal trajectory at `k * REACH_STEP_S`.
    nominal: Vec<Vec<PointNm>>,
    /// Exit time of each nominal trajectory.
    nominal_exit_s: Vec<f64>,
    /// The latest due time or nominal exit.
    horizon_s: f64,
    sep_nm: f64,
    vertical_ft: f64,
    /// `room_nm[i]`: the largest buffer a trajectory of `i` may keep (its nominal
    /// trajectory's, or [`MAX_PLAN_BUFFER_NM`] for any other): separation adds both.
    room_nm: Vec<f64>,
    /// `nominal_room_nm[i]`: the largest buffer of its nominal trajectory.
    nominal_room_nm: Vec<f64>,
}

impl<'c> ReachGrid<'c> {
    fn new(conflict: &'c Conflict, nominal: &Separation<'_>) -> Self {
        let wind_kt = strongest_wind_kt(conflict);
        let reach: Vec<Reach> = conflict
            .aircraft
            .iter()
            .map(|a| Reach::of(a, wind_kt))
            .collect();
        let n = conflict.aircraft.len();
        let horizon_s = (0..n)
            .map(|i| conflict.aircraft[i].due_s.max(nominal.set(i).t_exit_s[0]))
            .fold(0.0, f64::max);
        let steps = (horizon_s / REACH_STEP_S).ceil() as usize;
        let positions = (0..n)
            .map(|i| {
                let t = nominal.set(i).get(0);
                (0..=steps)
                    .map(|k| t.position_at(k as f64 * REACH_STEP_S))
                    .collect()
            })
            .collect();
        let nominal_room_nm: Vec<f64> = (0..n)
            .map(|i| {
                let legs = nominal.set(i).legs_of(0);
                legs.iter().map(|l| l.buffer_nm).fold(0.0, f64::max)
            })
            .collect();
        Self {
            conflict,
            reach,
            nominal: positions,
            nominal_exit_s: (0..n).map(|i| nominal.set(i).t_exit_s[0]).collect(),
            horizon_s,
            sep_nm: nominal.separation_nm(),
            vertical_ft: nominal.vertical_ft(),
            room_nm: nominal_room_nm
                .iter()
                .map(|&r| r.max(MAX_PLAN_BUFFER_NM))
                .collect(),
            nominal_room_nm,
        }
    }

    /// The grid times that cover a pair checked until `horizon_s` (the later of the two
    /// exits: [`Separation`] checks no further).
    fn samples_until(&self, horizon_s: f64) -> usize {
        let n = (horizon_s / REACH_STEP_S).floor() as usize + 1;
        n.min(self.nominal.first().map_or(0, Vec::len))
    }

    /// True when the level bands of `a` and `b` keep the vertical minimum at all times.
    fn levels_apart(&self, a: usize, b: usize) -> bool {
        self.vertical_ft > 0.0 && self.conflict.vertical_gap_ft(a, b) >= self.vertical_ft
    }

    /// How much two aircraft may close in on each other between two grid times, plus the
    /// minimum: what a gap at a grid time must exceed.
    fn closing_nm(&self, a: usize, b: usize) -> f64 {
        let v = self.reach[a].speed_nm_per_s + self.reach[b].speed_nm_per_s;
        self.sep_nm + v * REACH_STEP_S
    }

    /// What a gap between the discs must be at a grid time so that it stays above the
    /// minimum until the next (both aircraft's largest buffers added).
    fn threshold_nm(&self, a: usize, b: usize) -> f64 {
        self.closing_nm(a, b) + self.room_nm[a] + self.room_nm[b]
    }

    /// Grid times over the horizon.
    fn grid_len(&self) -> usize {
        self.nominal.first().map_or(0, Vec::len)
    }

    /// False when no trajectory of the manoeuvrable `a` can come within the minimum of the
    /// nominal trajectory of `b`: at every grid time, `b` is clear of `a`'s discs or, when
    /// `a` is held to a corridor of widths `corridor_nm` (which hold its buffer), of the
    /// corridor.
    fn reaches_nominal(&self, a: usize, b: usize, corridor_nm: Option<&[f64]>) -> bool {
        if self.levels_apart(a, b) {
            return false;
        }
        let threshold = self.threshold_nm(a, b);
        let corridor_threshold = self.closing_nm(a, b) + self.nominal_room_nm[b];
        let r = &self.reach[a];
        let samples = self.samples_until(r.due_s.max(self.nominal_exit_s[b]));
        (0..samples).any(|k| {
            let p = self.nominal[b][k];
            let t = k as f64 * REACH_STEP_S;
            let in_discs = r
                .discs(t)
                .iter()
                .all(|&(c, radius)| (p - c).norm() - radius < threshold);
            let width_nm = corridor_nm.and_then(|w| w.get(k).copied());
            in_discs
                && width_nm.is_none_or(|w| (p - self.nominal[a][k]).norm() - w < corridor_threshold)
        })
    }

    /// True when the level bands of `a` and `b` as they fly now (with no level change
    /// ordered) keep the vertical minimum at all times.
    fn profiles_apart(&self, a: usize, b: usize) -> bool {
        let (lo_a, hi_a) = self.conflict.aircraft[a].vertical.band_ft();
        let (lo_b, hi_b) = self.conflict.aircraft[b].vertical.band_ft();
        self.vertical_ft > 0.0 && (lo_b - hi_a).max(lo_a - hi_b) >= self.vertical_ft
    }

    /// The grid times at which a trajectory of `a` can come within the minimum of one of `c`
    /// (both manoeuvrable; none when never), each with the most two corridors around them
    /// may add up to then so that they cannot: the gap between their nominal positions, less
    /// what it must exceed.
    fn corridor_room_nm(&self, a: usize, c: usize) -> Room {
        if self.levels_apart(a, c) {
            return Vec::new();
        }
        self.horizontal_room_nm(a, c)
    }

    /// [`ReachGrid::corridor_room_nm`] in the plane alone, whatever the levels.
    fn horizontal_room_nm(&self, a: usize, c: usize) -> Room {
        let threshold = self.threshold_nm(a, c);
        let closing = self.closing_nm(a, c);
        let (ra, rc) = (&self.reach[a], &self.reach[c]);
        (0..self.samples_until(ra.due_s.max(rc.due_s)))
            .filter(|&k| {
                let t = k as f64 * REACH_STEP_S;
                let (da, dc) = (ra.discs(t), rc.discs(t));
                da.iter().all(|&(ca, r_a)| {
                    dc.iter()
                        .all(|&(cc, r_c)| (ca - cc).norm() - r_a - r_c < threshold)
                })
            })
            .map(|k| {
                (
                    k,
                    (self.nominal[a][k] - self.nominal[c][k]).norm() - closing,
                )
            })
            .collect()
    }
}

/// One cluster ready to solve.
struct Plan {
    cluster: Cluster,
    conflict: Conflict,
    /// Index in the cluster's instance -> index in the sector.
    map: Vec<usize>,
    /// Nominal fuel of its neighbours, grams: counted in its costs, not its members'.
    neighbours_g: i64,
    /// Nominal fuel of its members, grams: what they cost while it has no plan.
    members_nominal_g: i64,
    workers: usize,
    /// Members that may manoeuvre.
    moving: usize,
}

/// The conflict of one cluster: its members as requested (each held to its corridor, when
/// it has one), its neighbours locked, in sector order.
fn cluster_conflict(
    conflict: &Conflict,
    cluster: &Cluster,
    partition: &Partition,
) -> (Conflict, Vec<usize>) {
    let mut map: Vec<usize> = cluster
        .members
        .iter()
        .chain(&cluster.neighbours)
        .copied()
        .collect();
    map.sort_unstable();
    let aircraft = map
        .iter()
        .map(|&i| {
            let mut a = conflict.aircraft[i].clone();
            if cluster.neighbours.contains(&i) {
                a.manoeuvrable = false;
            }
            a.corridor = partition.corridor_nm[i]
                .as_ref()
                .filter(|_| a.manoeuvrable)
                .map(|width_nm| Corridor {
                    step_s: REACH_STEP_S,
                    width_nm: width_nm.clone(),
                });
            a
        })
        .collect();
    let sub = Conflict {
        aircraft,
        separation: conflict.separation,
        zones: conflict.zones.clone(),
        wind: conflict.wind.clone(),
        execution: conflict.execution,
        levels: conflict.levels,
        order_weights: conflict.order_weights,
        warnings: Vec::new(),
        projection: conflict.projection,
    };
    (sub, map)
}

/// Search threads per cluster: `total` shared out, the remainder to the clusters with the
/// most aircraft to move; at least one each (more clusters than threads share the cores).
fn split_workers(total: usize, weights: &[usize]) -> Vec<usize> {
    let k = weights.len();
    if k == 0 || total <= k {
        return vec![1; k];
    }
    let mut workers = vec![total / k; k];
    let mut order: Vec<usize> = (0..k).collect();
    order.sort_by_key(|&i| Reverse(weights[i]));
    for &i in order.iter().take(total % k) {
        workers[i] += 1;
    }
    workers
}

/// A cluster's first run (with more clusters than threads) ends at its first separated
/// plan or after this long, whichever comes first; it runs again, to the end, once every
/// cluster has had its first run (the unresolved ones first).
pub const FIRST_PLAN_SLICE: Duration = Duration::from_millis(500);

/// What a whole-sector push was, to decide whether the next one is news.
#[derive(Debug, Clone, Copy)]
struct Pushed {
    cost_g: i64,
    separated: bool,
    proven_optimal: bool,
    /// Every cluster has a plan (separated or a best effort).
    complete: bool,
    /// Clusters with a separated plan.
    resolved: usize,
}

impl Pushed {
    /// Whether `self` is news after `last`: while partial, one more cluster resolved or a
    /// lower cost; the first complete one; then as a single solve's stream (a lower cost, or
    /// the same now proven optimal; anything while some cluster has only a best effort).
    fn is_news_after(&self, last: Option<Pushed>) -> bool {
        let Some(last) = last else {
            return true;
        };
        match (last.complete, self.complete) {
            (_, false) => self.resolved > last.resolved || self.cost_g < last.cost_g,
            (false, true) => true,
            (true, true) => match (last.separated, self.separated) {
                (true, true) => {
                    self.cost_g < last.cost_g
                        || (self.cost_g == last.cost_g
                            && self.proven_optimal
                            && !last.proven_optimal)
                }
                (true, false) => false,
                (false, _) => true,
            },
        }
    }
}

/// The clusters' bests and what was pushed.
#[derive(Default)]
struct State {
    bests: Vec<Option<Arc<Improvement>>>,
    /// A cluster improved since the last look.
    dirty: bool,
    /// The cluster that improved last: its producer and discretisation label the push.
    trigger: usize,
    last: Option<Pushed>,
    pushed: u64,
    best: Option<Improvement>,
}

/// A whole-sector advisory to push.
struct Snapshot {
    bests: Vec<Option<Arc<Improvement>>>,
    trigger: usize,
    pushed: Pushed,
}

/// The nominal side of the sector: everybody's nominal trajectory and advisory.
struct NominalSide {
    advisory: Advisory,
    cost_g: Vec<i64>,
    /// The smallest distance over pairs of aircraft in no cluster (they never move).
    still_min_nm: MinNm,
}

/// One sector solve: the plans, the nominal side, and the stream.
struct Sector<'a> {
    conflict: &'a Conflict,
    ladder: Vec<Discretisation>,
    /// The search each cluster's rungs run (the request's `solver`).
    rung_solver: RungSolver,
    /// Search threads in all.
    threads: usize,
    nominal: NominalSide,
    /// In order of urgency.
    plans: Vec<Plan>,
    /// `member_of[i]`: the cluster aircraft `i` is a member of.
    member_of: Vec<Option<usize>>,
    /// Nominal fuel of the aircraft in no cluster, grams.
    still_g: i64,
    sink: &'a dyn Sink,
    state: Mutex<State>,
    /// Held while pushing to the sink: one call at a time.
    push: Mutex<()>,
}

/// The clusters still to run, with more clusters than threads: first runs in order of
/// urgency, then second runs.
struct Queue {
    first: VecDeque<usize>,
    again: Vec<usize>,
    /// First runs under way (each may add a second run).
    running_first: usize,
}

impl<'a> Sector<'a> {
    fn new(
        conflict: &'a Conflict,
        nominal: &'a Instance<'a>,
        partition: &Partition,
        cfg: &AnytimeConfig,
        sink: &'a dyn Sink,
    ) -> Self {
        let n = conflict.aircraft.len();
        let cost_g: Vec<i64> = nominal.sets().iter().map(|s| s.cost_g[0]).collect();
        let mut member_of = vec![None; n];
        for (k, c) in partition.clusters.iter().enumerate() {
            for &i in &c.members {
                member_of[i] = Some(k);
            }
        }
        let threads = cfg.workers.max(1);
        let weights: Vec<usize> = partition.clusters.iter().map(|c| c.members.len()).collect();
        let workers = if weights.len() <= threads {
            split_workers(threads, &weights)
        } else {
            vec![1; weights.len()]
        };
        let plans = partition
            .clusters
            .iter()
            .zip(workers)
            .map(|(c, workers)| {
                let (sub, map) = cluster_conflict(conflict, c, partition);
                Plan {
                    cluster: c.clone(),
                    conflict: sub,
                    map,
                    neighbours_g: c.neighbours.iter().map(|&j| cost_g[j]).sum(),
                    members_nominal_g: c.members.iter().map(|&j| cost_g[j]).sum(),
                    workers,
                    moving: c
                        .members
                        .iter()
                        .filter(|&&i| conflict.aircraft[i].manoeuvrable)
                        .count(),
                }
            })
            .collect::<Vec<_>>();
        let advisory = nominal.advisory(&vec![0; n]);
        let still_min_nm = still_min_nm(conflict, nominal, &member_of);
        let still_g = (0..n)
            .filter(|&i| member_of[i].is_none())
            .map(|i| cost_g[i])
            .sum();
        Self {
            conflict,
            ladder: cfg.ladder.clone(),
            rung_solver: cfg.rung_solver,
            threads,
            nominal: NominalSide {
                advisory,
                cost_g,
                still_min_nm,
            },
            member_of,
            still_g,
            sink,
            state: Mutex::new(State {
                bests: vec![None; plans.len()],
                ..State::default()
            }),
            plans,
            push: Mutex::new(()),
        }
    }

    /// Solves every cluster, each on its own budget drawing on one memory account, under
    /// the caller's deadline and cancel flag. With no more clusters than threads, they run
    /// at once, the threads shared out. With more, the threads take them in order of
    /// urgency: each first until its first separated plan (or [`FIRST_PLAN_SLICE`]), then,
    /// once none is left for a first run, again to the end (those without a plan first).
    /// Under a step budget the clusters run one after the other in order of urgency (each
    /// with the whole step budget), so that the stream is deterministic.
    fn run(&self, budget: &Budget) -> Vec<DriverStop> {
        if self.plans.is_empty() {
            self.push_direct();
            return Vec::new();
        }
        let account = budget
            .memory_account()
            .cloned()
            .unwrap_or_else(|| Arc::new(MemoryAccount::new(budget.memory_limit_bytes)));
        let k_all = self.plans.len();
        if budget.has_step_limit() {
            return (0..k_all)
                .map(|k| self.solve_cluster(k, false, budget, &account))
                .collect();
        }
        if k_all <= self.threads {
            return std::thread::scope(|scope| {
                let handles: Vec<_> = (0..k_all)
                    .map(|k| {
                        let account = &account;
                        scope.spawn(move || self.solve_cluster(k, false, budget, account))
                    })
                    .collect();
                handles
                    .into_iter()
                    .map(|h| h.join().unwrap_or_else(|p| std::panic::resume_unwind(p)))
                    .collect()
            });
        }
        let queue = Mutex::new(Queue {
            first: (0..k_all).collect(),
            again: Vec::new(),
            running_first: 0,
        });
        let wake = Condvar::new();
        let stops: Mutex<Vec<Option<DriverStop>>> = Mutex::new(vec![None; k_all]);
        let work = || {
            while let Some((k, first)) = self.next_job(&queue, &wake) {
                let stop = self.solve_cluster(k, first, budget, &account);
                // A first run stopped by its own flag or slice, with the caller's budget
                // left, runs again.
                let again = first
                    && matches!(stop, DriverStop::Cancelled | DriverStop::Deadline)
                    && budget.check().is_ok();
                if let Ok(mut q) = queue.lock() {
                    if first {
                        q.running_first -= 1;
                    }
                    if again {
                        q.again.push(k);
                    }
                }
                wake.notify_all();
                if !again {
                    if let Ok(mut s) = stops.lock() {
                        s[k] = Some(stop);
                    }
                }
            }
        };
        std::thread::scope(|scope| {
            let handles: Vec<_> = (0..self.threads.min(k_all))
                .map(|_| scope.spawn(work))
                .collect();
            for h in handles {
                h.join().unwrap_or_else(|p| std::panic::resume_unwind(p));
            }
        });
        let fallback = budget
            .check()
            .err()
            .map_or(DriverStop::Deadline, driver_stop);
        stops
            .into_inner()
            .unwrap_or_default()
            .into_iter()
            .map(|s| s.unwrap_or(fallback))
            .collect()
    }

    /// The next cluster to run and whether it is its first run; `None` when none is left.
    /// A second run goes to the most urgent cluster without a separated plan, else the
    /// most urgent one.
    fn next_job(&self, queue: &Mutex<Queue>, wake: &Condvar) -> Option<(usize, bool)> {
        let mut q = queue.lock().ok()?;
        loop {
            if let Some(k) = q.first.pop_front() {
                q.running_first += 1;
                return Some((k, true));
            }
            if !q.again.is_empty() {
                let resolved = |k: usize| {
                    self.state
                        .lock()
                        .is_ok_and(|st| st.bests[k].as_ref().is_some_and(|b| b.advisory.separated))
                };
                let pick =
                    (0..q.again.len()).min_by_key(|&i| (resolved(q.again[i]), q.again[i]))?;
                return Some((q.again.swap_remove(pick), false));
            }
            if q.running_first == 0 {
                return None;
            }
            q = wake.wait(q).ok()?;
        }
    }

    /// Runs the anytime driver on cluster `k`: a first run stops at its first separated
    /// plan or after [`FIRST_PLAN_SLICE`].
    fn solve_cluster(
        &self,
        k: usize,
        first: bool,
        budget: &Budget,
        account: &Arc<MemoryAccount>,
    ) -> DriverStop {
        let plan = &self.plans[k];
        let cfg = AnytimeConfig {
            ladder: self.ladder.clone(),
            workers: plan.workers,
            rung_solver: self.rung_solver,
        };
        let mut b = cluster_budget(budget, account);
        let halt = first.then(|| Arc::new(AtomicBool::new(false)));
        if let Some(flag) = &halt {
            b = b.with_halt(Arc::clone(flag)).with_slice(FIRST_PLAN_SLICE);
        }
        let sink = ClusterSink {
            sector: self,
            k,
            halt,
        };
        solve_anytime(&plan.conflict, &cfg, &b, &sink).stop
    }

    /// No cluster: the nominal trajectories are the one advisory, with no orders.
    fn push_direct(&self) {
        let cost_g = self.nominal.cost_g.iter().sum();
        let imp = Improvement {
            producer: Producer::Direct,
            discretisation: NOMINAL,
            proven_optimal: true,
            cost_g,
            advisory: self.nominal.advisory.clone(),
            clusters: Vec::new(),
        };
        if let Ok(_pushing) = self.push.lock() {
            self.sink.improvement(&imp);
        }
        if let Ok(mut st) = self.state.lock() {
            st.pushed += 1;
            st.best = Some(imp);
        }
    }

    /// A cluster's improvement: kept when it is better than the cluster's best (a later run
    /// starts its ladder again), and pushed as a whole-sector advisory when it is news.
    fn improved(&self, k: usize, imp: &Improvement) {
        if let Ok(mut st) = self.state.lock() {
            let better = match &st.bests[k] {
                None => true,
                Some(b) => is_better(b, imp),
            };
            if !better {
                return;
            }
            st.bests[k] = Some(Arc::new(imp.clone()));
            st.trigger = k;
            st.dirty = true;
        }
        self.flush();
    }

    /// Pushes what is news, unless another thread is pushing: that one looks again before
    /// it lets go, so no improvement is left behind.
    fn flush(&self) {
        loop {
            let Ok(pushing) = self.push.try_lock() else {
                return;
            };
            while let Some(snapshot) = self.take() {
                self.emit(&snapshot);
            }
            drop(pushing);
            if !self.state.lock().is_ok_and(|st| st.dirty) {
                return;
            }
        }
    }

    /// The next whole-sector advisory to push, if the clusters' bests make news: from the
    /// first separated plan of any cluster on.
    fn take(&self) -> Option<Snapshot> {
        let mut st = self.state.lock().ok()?;
        if !st.dirty {
            return None;
        }
        st.dirty = false;
        let complete = st.bests.iter().all(Option::is_some);
        let separated_of =
            |b: &Option<Arc<Improvement>>| b.as_ref().filter(|b| b.advisory.separated).is_some();
        let resolved = st.bests.iter().filter(|b| separated_of(b)).count();
        if !complete && resolved == 0 {
            return None;
        }
        let members_g: i64 = st
            .bests
            .iter()
            .zip(&self.plans)
            .map(|(b, p)| match b {
                Some(b) if complete || b.advisory.separated => b.cost_g - p.neighbours_g,
                _ => p.members_nominal_g,
            })
            .sum();
        let all = |f: fn(&Improvement) -> bool| complete && st.bests.iter().flatten().all(|b| f(b));
        let now = Pushed {
            cost_g: members_g + self.still_g,
            separated: all(|b| b.advisory.separated),
            proven_optimal: all(|b| b.proven_optimal),
            complete,
            resolved,
        };
        if !now.is_news_after(st.last) {
            return None;
        }
        Some(Snapshot {
            bests: st.bests.clone(),
            trigger: st.trigger,
            pushed: now,
        })
    }

    /// Builds and pushes one whole-sector advisory (the caller holds `push`). A partial one
    /// that would read as separated (its pending clusters in loss only at the solver's
    /// margin) is not pushed: it could cost less than the complete one to come.
    fn emit(&self, snapshot: &Snapshot) {
        let advisory = self.compose(&snapshot.bests, snapshot.pushed.complete);
        if !snapshot.pushed.complete && advisory.separated {
            return;
        }
        let by = snapshot.bests[snapshot.trigger].as_ref();
        let imp = Improvement {
            producer: by.map_or(Producer::Direct, |b| b.producer),
            discretisation: by.map_or(NOMINAL, |b| b.discretisation),
            proven_optimal: snapshot.pushed.proven_optimal,
            cost_g: snapshot.pushed.cost_g,
            advisory,
            clusters: (0..self.plans.len())
                .map(|k| self.view(k, snapshot.bests[k].as_deref()))
                .collect(),
        };
        self.sink.improvement(&imp);
        if let Ok(mut st) = self.state.lock() {
            st.last = Some(snapshot.pushed);
            st.pushed += 1;
            st.best = Some(imp);
        }
    }

    /// What cluster `k` stands at with `best`.
    fn view(&self, k: usize, best: Option<&Improvement>) -> ClusterView {
        let plan = &self.plans[k];
        ClusterView {
            id: k,
            members: plan.cluster.members.clone(),
            moving: plan.moving,
            locked: plan.map.len() - plan.moving,
            state: match best {
                None => ClusterState::Pending,
                Some(b) if b.advisory.separated => ClusterState::Resolved,
                Some(_) => ClusterState::BestEffort,
            },
            first_loss_s: plan.cluster.first_loss_s,
        }
    }

    /// The whole-sector advisory: each member as its cluster's best flies it (in a partial
    /// advisory only the resolved clusters' members), everybody else on the nominal
    /// trajectory; the separation figures over every pair ([`advisory::assemble`], on the
    /// legs the clusters chose): the pairs of aircraft in no cluster from the nominal side.
    fn compose(&self, bests: &[Option<Arc<Improvement>>], complete: bool) -> Advisory {
        let mut aircraft: Vec<AircraftAdvisory> = self.nominal.advisory.aircraft.clone();
        for (k, (plan, best)) in self.plans.iter().zip(bests).enumerate() {
            let Some(best) = best.as_ref().filter(|b| complete || b.advisory.separated) else {
                continue;
            };
            for (pos, &i) in plan.map.iter().enumerate() {
                if self.member_of[i] == Some(k) {
                    aircraft[i] = best.advisory.aircraft[pos].clone();
                }
            }
        }
        // A pending cluster's members fly their nominal trajectories and are checked too.
        let still = |i: usize| self.member_of[i].is_none();
        advisory::assemble(
            self.conflict,
            aircraft,
            &|i, j| !(still(i) && still(j)),
            self.nominal.still_min_nm,
        )
    }

    /// A rung of cluster `k`, named by the cluster.
    fn progress(&self, k: usize, p: &Progress) {
        // A rung's bound is a cluster's, not the sector's: it is left out.
        if p.phase == Phase::Bounded {
            return;
        }
        let best = self.state.lock().ok().and_then(|st| st.bests[k].clone());
        let cluster = Some(self.view(k, best.as_deref()));
        if let Ok(_pushing) = self.push.lock() {
            self.sink.progress(&Progress {
                bound: None,
                cluster,
                ..p.clone()
            });
        }
    }

    /// The driver's result from the clusters' ends.
    fn finish(self, partition: Partition, stops: Vec<DriverStop>) -> SectorResult {
        let views: Vec<ClusterView> = self
            .state
            .lock()
            .map(|st| {
                (0..self.plans.len())
                    .map(|k| self.view(k, st.bests[k].as_deref()))
                    .collect()
            })
            .unwrap_or_default();
        let st = self.state.into_inner().unwrap_or_default();
        let clusters: Vec<ClusterOutcome> = self
            .plans
            .iter()
            .zip(&stops)
            .zip(&st.bests)
            .zip(views)
            .map(|(((plan, &stop), best), view)| ClusterOutcome {
                view,
                cluster: plan.cluster.clone(),
                workers: plan.workers,
                stop,
                members_cost_g: best.as_ref().map(|b| b.cost_g - plan.neighbours_g),
                separated: best.as_ref().is_some_and(|b| b.advisory.separated),
                proven_optimal: best.as_ref().is_some_and(|b| b.proven_optimal),
            })
            .collect();
        let stop = if st.best.is_none() && stops.contains(&DriverStop::NoSolution) {
            DriverStop::NoSolution
        } else {
            [
                DriverStop::Cancelled,
                DriverStop::Deadline,
                DriverStop::Steps,
            ]
            .into_iter()
            .find(|s| stops.contains(s))
            .unwrap_or(if st.best.is_some() {
                DriverStop::Exhausted
            } else {
                DriverStop::NoSolution
            })
        };
        SectorResult {
            result: AnytimeResult {
                stop,
                best: st.best,
                improvements: st.pushed,
            },
            partition: Some(partition),
            clusters,
        }
    }
}

/// One cluster's budget: the caller's deadline, cancel flag, per-search memory limit and
/// step limit, and the memory account all clusters share.
fn cluster_budget(budget: &Budget, account: &Arc<MemoryAccount>) -> Budget {
    let mut b = Budget::unlimited()
        .with_cancel(budget.cancel_flag())
        .with_memory_limit(budget.memory_limit_bytes)
        .with_memory_account(Arc::clone(account));
    if let Some(deadline) = budget.deadline() {
        b = b.with_deadline(deadline);
    }
    if let Some(steps) = budget.step_limit() {
        b = b.with_step_limit(steps);
    }
    b
}

/// Whether `new` is a better best for a cluster than `old`: separated beats a best effort;
/// among separated plans, a lower cost or the same one proven optimal; among best efforts,
/// a larger separation kept as flown, then a lower cost.
fn is_better(old: &Improvement, new: &Improvement) -> bool {
    match (old.advisory.separated, new.advisory.separated) {
        (false, true) => true,
        (true, false) => false,
        (true, true) => {
            new.cost_g < old.cost_g
                || (new.cost_g == old.cost_g && new.proven_optimal && !old.proven_optimal)
        }
        (false, false) => {
            let kept = |i: &Improvement| i.advisory.min_separation_flown_nm.unwrap_or(f64::MIN);
            kept(new) > kept(old) || (kept(new) == kept(old) && new.cost_g < old.cost_g)
        }
    }
}

/// A cluster's sink: its improvements go to the sector's stream; on a first run, the first
/// separated one also stops the run (`halt`).
struct ClusterSink<'s, 'a> {
    sector: &'s Sector<'a>,
    k: usize,
    halt: Option<Arc<AtomicBool>>,
}

impl Sink for ClusterSink<'_, '_> {
    fn improvement(&self, improvement: &Improvement) {
        self.sector.improved(self.k, improvement);
        if let Some(halt) = self
            .halt
            .as_ref()
            .filter(|_| improvement.advisory.separated)
        {
            halt.store(true, Ordering::Relaxed);
        }
    }

    fn progress(&self, progress: &Progress) {
        self.sector.progress(self.k, progress);
    }
}

/// The smallest distance between two aircraft that no cluster moves, on their nominal
/// trajectories, at the conflict's minima, planned and as flown.
fn still_min_nm(conflict: &Conflict, nominal: &Instance<'_>, member_of: &[Option<usize>]) -> MinNm {
    let sets = nominal.sets();
    let vertical_ft = conflict.separation.vertical_ft;
    let still: Vec<usize> = (0..sets.len())
        .filter(|&i| member_of[i].is_none())
        .collect();
    let (mut min_nm, mut flown_nm): MinNm = (None, None);
    let lower = |m: Option<f64>, d: f64| {
        if d.is_finite() {
            Some(m.map_or(d, |m| m.min(d)))
        } else {
            m
        }
    };
    for (k, &i) in still.iter().enumerate() {
        for &j in &still[k + 1..] {
            if conflict.vertically_separated(i, j) {
                continue;
            }
            let (a, b) = (sets[i].get(0), sets[j].get(0));
            min_nm = lower(min_nm, separation::min_distance_nm(a, b, vertical_ft));
            flown_nm = lower(
                flown_nm,
                separation::min_flown_distance_nm(a, b, vertical_ft),
            );
        }
    }
    (min_nm, flown_nm)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::advisory::Breakpoint;
    use crate::anytime::{default_ladder, Collect};
    use crate::geometry::VectorNm;
    use crate::model::{ConflictSpec, Limits, Position};
    use crate::scenario::{self, Noise};
    use crate::trajectory::generate;

    fn limits() -> Limits {
        Limits {
            max_aircraft: SECTOR_MAX_AIRCRAFT,
            ..Limits::default()
        }
    }

    fn sector_conflict(n: usize, seed: u64) -> Conflict {
        Conflict::new(&scenario::sector(n, seed, Noise::PAPER), &limits()).expect("valid")
    }

    fn small(rungs: usize, workers: usize) -> AnytimeConfig {
        AnytimeConfig {
            ladder: default_ladder().into_iter().take(rungs).collect(),
            workers,
            ..AnytimeConfig::default()
        }
    }

    /// The aircraft of `spec` moved by `(dx, dy)` NM and renamed with `prefix`.
    fn shifted(spec: &ConflictSpec, dx: f64, dy: f64, prefix: &str) -> ConflictSpec {
        let mut out = spec.clone();
        let by = |p: Position| match p {
            Position::Plane(q) => Position::Plane(q + VectorNm::new(dx, dy)),
            geo => geo,
        };
        for a in &mut out.aircraft {
            a.callsign = format!("{prefix}{}", a.callsign);
            a.position = by(a.position);
            a.exit = by(a.exit);
        }
        out
    }

    /// The independent oracle: positions by the wire's motion rule from the breakpoints alone,
    /// every second; true when `a` and `b` are at least 5 NM or 1000 ft apart at each sample.
    fn sampled_separated(a: &AircraftAdvisory, b: &AircraftAdvisory) -> bool {
        let state = |points: &[Breakpoint], t: f64| {
            let k = points.partition_point(|p| p.t_s <= t).saturating_sub(1);
            let p = &points[k];
            let dt = t - p.t_s;
            let acc = points
                .get(k + 1)
                .map_or(0.0, |n| (n.speed_kt - p.speed_kt) / (n.t_s - p.t_s));
            let along_nm = (p.speed_kt * dt + 0.5 * acc * dt * dt) / 3600.0;
            let (h, tr) = (p.heading_deg.to_radians(), p.track_deg.to_radians());
            let wind = (
                tr.sin() * p.ground_speed_kt - h.sin() * p.speed_kt,
                tr.cos() * p.ground_speed_kt - h.cos() * p.speed_kt,
            );
            let x = p.position.x + h.sin() * along_nm + wind.0 * dt / 3600.0;
            let y = p.position.y + h.cos() * along_nm + wind.1 * dt / 3600.0;
            (x, y, p.alt_ft + p.vertical_rate_fpm * dt / 60.0)
        };
        let end = a.exit_t_s.max(b.exit_t_s);
        (0..=end.ceil() as usize).all(|t| {
            let t = (t as f64).min(end);
            let (pa, pb) = (state(&a.trajectory, t), state(&b.trajectory, t));
            let d = ((pa.0 - pb.0).powi(2) + (pa.1 - pb.1).powi(2)).sqrt();
            d >= 5.0 - 1e-6 || (pa.2 - pb.2).abs() >= 1000.0 - 1e-6
        })
    }

    fn all_sampled_separated(adv: &Advisory) -> bool {
        let n = adv.aircraft.len();
        (0..n).all(|i| ((i + 1)..n).all(|j| sampled_separated(&adv.aircraft[i], &adv.aircraft[j])))
    }

    /// The reach bound holds for every trajectory the generator makes, on rungs with one to
    /// three orders and the largest granularity, in wind, climbing or not: sampled every 10 s
    /// to twice the due time, each position is inside both discs.
    #[test]
    fn every_generated_trajectory_stays_within_its_reach() {
        let c = sector_conflict(40, 2);
        let wind_kt = strongest_wind_kt(&c);
        let climbing = c.aircraft.iter().position(|a| !a.vertical.is_level());
        let picks = [Some(0), Some(1), climbing];
        let rungs = [(2, 1, 1), (3, 2, 2), (4, 3, 2), (2, 2, 3)];
        let mut checked = 0;
        for i in picks.into_iter().flatten() {
            let ac = &c.aircraft[i];
            let r = Reach::of(ac, wind_kt);
            for (p, m, g) in rungs {
                let d = Discretisation::new(p, m, g);
                let set = generate(ac, &c.zones, &c.wind, &c.execution, &d, &|| false).set;
                for k in 0..set.len() {
                    let t = set.get(k);
                    for step in 0..=((2.0 * ac.due_s / 10.0) as usize) {
                        let t_s = step as f64 * 10.0;
                        let q = t.position_at(t_s);
                        assert!((q - r.start).norm() <= r.from_start_nm(t_s) + 1e-6);
                        assert!((q - r.exit).norm() <= r.from_exit_nm(t_s) + 1e-6);
                        checked += 1;
                    }
                }
            }
        }
        assert!(checked > 10_000, "{checked}");
    }

    /// Two crossings 500 NM apart and a lone aircraft: two clusters, each solved as it is
    /// alone (the same optimum), the lone aircraft on its nominal trajectory with no orders.
    #[test]
    fn far_apart_conflicts_are_split_and_solved_as_alone() {
        let pair = scenario::crossing_flows(2, 1, Noise::NONE);
        let mut spec = shifted(&pair, 0.0, 0.0, "A");
        spec.aircraft
            .extend(shifted(&pair, 0.0, 500.0, "B").aircraft);
        let mut lone = shifted(&pair, 250.0, 250.0, "L").aircraft.remove(0);
        lone.callsign = "LONE".into();
        spec.aircraft.push(lone);
        let c = Conflict::new(&spec, &limits()).expect("valid");
        let p = partition(&c, &Budget::unlimited())
            .expect("runs")
            .expect("nominal");
        assert_eq!(p.conflicts, vec![[0, 1], [2, 3]]);
        let members: Vec<&[usize]> = p.clusters.iter().map(|c| &c.members[..]).collect();
        assert_eq!(members, vec![&[0, 1][..], &[2, 3][..]]);
        assert!(p.clusters.iter().all(|c| c.neighbours.is_empty()));

        let cfg = small(4, 2);
        let sink = Collect::default();
        let out = solve_sector_detailed(&c, &cfg, &Budget::unlimited(), &sink);
        assert_eq!(out.result.stop, DriverStop::Exhausted);
        let best = out.result.best.expect("a solution");
        assert!(best.advisory.separated, "{:?}", out.clusters);
        assert!(best.advisory.aircraft[4].orders.is_empty());

        let alone = |spec: &ConflictSpec| {
            let c = Conflict::new(spec, &limits()).expect("valid");
            let r = solve_anytime(&c, &cfg, &Budget::unlimited(), &Collect::default());
            r.best.expect("solved").cost_g
        };
        let lone_g = {
            let locked = locked_copy(&c);
            let i = Instance::generate(&locked, NOMINAL, &Budget::unlimited()).expect("ok");
            i.sets()[4].cost_g[0]
        };
        let a = alone(&shifted(&pair, 0.0, 0.0, "A"));
        let b = alone(&shifted(&pair, 0.0, 500.0, "B"));
        assert_eq!(best.cost_g, a + b + lone_g);
        let costs: Vec<i64> = out
            .clusters
            .iter()
            .filter_map(|o| o.members_cost_g)
            .collect();
        assert_eq!(costs, vec![a, b]);
    }

    /// An aircraft in no conflict but within reach of a cluster is locked in its instance:
    /// never ordered, on its nominal trajectory, and the cluster's solution keeps clear of it
    /// (the sampled oracle over every pair).
    #[test]
    fn a_cluster_keeps_clear_of_its_locked_neighbour() {
        let pair = scenario::crossing_flows(2, 1, Noise::NONE);
        let mut spec = pair.clone();
        // Level with the crossing, beside the eastbound one 12 NM south of its track: clear
        // of both on the direct flights (6.4 NM from the northbound one), in the way of a
        // turn to the right.
        let mut side = shifted(&pair, 0.0, -12.0, "S").aircraft.remove(0);
        side.callsign = "SIDE".into();
        spec.aircraft.push(side);
        let c = Conflict::new(&spec, &limits()).expect("valid");
        let p = partition(&c, &Budget::unlimited())
            .expect("runs")
            .expect("nominal");
        assert_eq!(p.conflicts, vec![[0, 1]]);
        assert_eq!(p.clusters[0].neighbours, vec![2]);
        // Three aircraft and one cluster: solved as before; the sector path is checked on
        // the same traffic beside a far-away copy (two clusters).
        spec.aircraft
            .extend(shifted(&pair, 0.0, 600.0, "F").aircraft);
        let c = Conflict::new(&spec, &limits()).expect("valid");
        let sink = Collect::default();
        let out = solve_sector_detailed(&c, &small(5, 2), &Budget::unlimited(), &sink);
        assert_eq!(out.clusters.len(), 2);
        let imps = sink.improvements();
        assert!(!imps.is_empty());
        let nominal = {
            let locked = locked_copy(&c);
            let i = Instance::generate(&locked, NOMINAL, &Budget::unlimited()).expect("ok");
            i.advisory(&[0; 5])
        };
        // The advisories before both clusters are resolved are partial: not separated.
        let complete =
            |i: &Improvement| i.clusters.iter().all(|c| c.state == ClusterState::Resolved);
        assert!(imps.iter().any(complete));
        for imp in imps.iter() {
            assert_eq!(imp.advisory.separated, complete(imp));
            assert_eq!(imp.advisory.aircraft[2], nominal.aircraft[2]);
        }
        for imp in imps.iter().filter(|i| complete(i)) {
            assert!(
                all_sampled_separated(&imp.advisory),
                "{:?}",
                imp.discretisation
            );
            assert!(imp.advisory.min_separation_nm.expect("close pairs") >= 5.0);
        }
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(6))]
        /// Over seeded sectors: aircraft in no conflict are never ordered and fly their
        /// nominal trajectories, the separated costs never rise, and every separated advisory
        /// passes the sampled oracle over every pair.
        #[test]
        fn sectors_move_only_conflicting_aircraft(seed in 0u64..1000) {
            let c = sector_conflict(100, seed);
            let budget = Budget::unlimited().with_step_limit(300_000);
            let sink = Collect::default();
            let out = solve_sector_detailed(&c, &small(3, 2), &budget, &sink);
            let in_conflict: Vec<usize> = out
                .partition
                .iter()
                .flat_map(|p| p.clusters.iter().flat_map(|c| c.members.iter().copied()))
                .collect();
            let imps = sink.improvements();
            let locked = locked_copy(&c);
            let nominal = Instance::generate(&locked, NOMINAL, &Budget::unlimited())
                .expect("ok")
                .advisory(&vec![0; c.aircraft.len()]);
            for imp in imps.iter() {
                for (i, a) in imp.advisory.aircraft.iter().enumerate() {
                    if !in_conflict.contains(&i) {
                        proptest::prop_assert!(a.orders.is_empty());
                        proptest::prop_assert_eq!(a, &nominal.aircraft[i]);
                    }
                }
                if imp.advisory.separated {
                    proptest::prop_assert!(all_sampled_separated(&imp.advisory));
                }
            }
            let separated: Vec<i64> =
                imps.iter().filter(|i| i.advisory.separated).map(|i| i.cost_g).collect();
            for w in separated.windows(2) {
                proptest::prop_assert!(w[1] <= w[0]);
            }
        }
    }

    /// The dense grid of issue 20: 200 aircraft over five levels.
    fn dense_grid() -> Conflict {
        let mut spec = scenario::airway_grid(200, 180.0, 1, Noise::PAPER);
        spec.levels = Some(crate::model::LevelsSpec::default());
        Conflict::new(&spec, &limits()).expect("valid")
    }

    /// A dense grid (which merging by reach turns into one cluster of most of its aircraft)
    /// stays many small clusters; the corridors of two clusters' movers never leave less than
    /// the minimum between them at any grid time their reach regions can meet; and every
    /// separated whole-sector advisory passes the sampled oracle over every pair.
    #[test]
    fn a_dense_grid_stays_split() {
        let c = dense_grid();
        let locked = locked_copy(&c);
        let nominal = Instance::generate(&locked, NOMINAL, &Budget::unlimited()).expect("ok");
        let sep = nominal.separation();
        let (held, p) = partition_of(&c, &sep);
        assert!(p.conflicts.len() >= 50, "{}", p.conflicts.len());
        let largest = p
            .clusters
            .iter()
            .map(|c| c.members.len())
            .max()
            .unwrap_or(0);
        assert!(p.clusters.len() >= 15, "{} clusters", p.clusters.len());
        assert!(largest <= 16, "largest cluster {largest}");
        let reach = ReachGrid::new(&held, &sep);
        let cluster_of = |i: usize| p.clusters.iter().position(|c| c.members.contains(&i));
        let movers: Vec<usize> = (0..c.aircraft.len())
            .filter(|&i| cluster_of(i).is_some() && c.aircraft[i].manoeuvrable)
            .collect();
        for (k, &a) in movers.iter().enumerate() {
            for &b in &movers[k + 1..] {
                if cluster_of(a) == cluster_of(b) {
                    continue;
                }
                let (wa, wb) = (&p.corridor_nm[a], &p.corridor_nm[b]);
                for (t, room_nm) in reach.corridor_room_nm(a, b) {
                    let w = |w: &Option<Vec<f64>>| w.as_ref().map_or(f64::INFINITY, |w| w[t]);
                    assert!(w(wa) + w(wb) <= room_nm + 1e-9, "{a} {b} at {t}");
                }
            }
        }
        let sink = Collect::default();
        let budget = Budget::unlimited().with_step_limit(100_000);
        let out = solve_sector_detailed(&c, &small(2, 1), &budget, &sink);
        assert_eq!(out.clusters.len(), p.clusters.len());
        let imps = sink.improvements();
        assert!(imps
            .iter()
            .any(|i| i.advisory.separated || !i.clusters.is_empty()));
        for imp in imps.iter().filter(|i| i.advisory.separated) {
            assert!(all_sampled_separated(&imp.advisory));
        }
    }

    /// The clusters are ordered by their first loss of separation, and (one after the other
    /// under a step budget) resolved in that order: each advisory resolves one more, the
    /// next most urgent, and carries its orders while the rest fly their nominal
    /// trajectories.
    #[test]
    fn clusters_are_resolved_in_order_of_urgency() {
        // Three crossings far apart, the second one timed to lose separation first.
        let pair = scenario::crossing_flows(2, 1, Noise::NONE);
        let mut spec = shifted(&pair, 0.0, 0.0, "A");
        let mut early = shifted(&pair, 0.0, 500.0, "B");
        for a in &mut early.aircraft {
            // Closer to the crossing: the loss comes earlier.
            if let Position::Plane(p) = &mut a.position {
                let to_exit = match a.exit {
                    Position::Plane(e) => e - *p,
                    Position::Geo(_) => VectorNm::zeros(),
                };
                *p += to_exit * 0.3;
            }
        }
        spec.aircraft.extend(early.aircraft);
        spec.aircraft
            .extend(shifted(&pair, 500.0, 0.0, "C").aircraft);
        let c = Conflict::new(&spec, &limits()).expect("valid");
        let p = partition(&c, &Budget::unlimited())
            .expect("runs")
            .expect("nominal");
        let firsts: Vec<f64> = p.clusters.iter().map(|c| c.first_loss_s).collect();
        assert!(firsts.windows(2).all(|w| w[0] <= w[1]), "{firsts:?}");
        assert_eq!(p.clusters[0].members, vec![2, 3], "{:?}", p.clusters);
        let sink = Collect::default();
        let budget = Budget::unlimited().with_step_limit(200_000);
        solve_sector_detailed(&c, &small(3, 2), &budget, &sink);
        let imps = sink.improvements();
        let resolved = |i: &Improvement| -> Vec<usize> {
            i.clusters
                .iter()
                .filter(|c| c.state == ClusterState::Resolved)
                .map(|c| c.id)
                .collect()
        };
        assert_eq!(resolved(&imps[0]), vec![0]);
        let partial = &imps[0];
        assert!(!partial.advisory.separated);
        assert!(partial.advisory.losses.iter().all(|l| !l.pair.contains(&2)));
        assert!(partial.advisory.aircraft[0].orders.is_empty());
        let mut seen = Vec::new();
        for imp in imps.iter() {
            for id in resolved(imp) {
                if !seen.contains(&id) {
                    seen.push(id);
                }
            }
        }
        assert_eq!(seen, vec![0, 1, 2]);
        assert!(imps.last().expect("some").advisory.separated);
    }

    /// While a hard cluster (a 24-aircraft Roundabout, seconds to its first separated plan)
    /// is still searching, the easy one's plan streams: a partial advisory with its orders,
    /// the hard cluster pending and flying its nominal trajectories (its losses listed).
    #[test]
    fn slow_a_partial_advisory_streams_while_a_hard_cluster_searches() {
        let hard = scenario::roundabout(24, 1, Noise::PAPER);
        let pair = scenario::crossing_flows(2, 1, Noise::NONE);
        let mut spec = shifted(&hard, 0.0, 0.0, "H");
        spec.aircraft
            .extend(shifted(&pair, 0.0, 600.0, "E").aircraft);
        let c = Conflict::new(&spec, &limits()).expect("valid");
        let sink = Collect::default();
        let budget = Budget::unlimited().with_timeout(std::time::Duration::from_secs(4));
        let out = solve_sector_detailed(
            &c,
            &AnytimeConfig {
                workers: 2,
                ..AnytimeConfig::default()
            },
            &budget,
            &sink,
        );
        assert_eq!(out.clusters.len(), 2);
        let imps = sink.improvements();
        let first = imps.first().expect("an advisory");
        let state = |i: &Improvement, members: usize| {
            i.clusters
                .iter()
                .find(|c| c.members.len() == members)
                .map(|c| c.state)
        };
        assert_eq!(state(first, 2), Some(ClusterState::Resolved));
        assert_eq!(state(first, 24), Some(ClusterState::Pending));
        assert!(!first.advisory.separated);
        assert!(first.advisory.aircraft[..24]
            .iter()
            .all(|a| a.orders.is_empty()));
        assert!(first.advisory.losses.iter().all(|l| l.pair[1] < 24));
        assert!(!first.advisory.losses.is_empty());
        assert!(first.advisory.aircraft[24..]
            .iter()
            .any(|a| !a.orders.is_empty()));
    }

    /// Three crossings stacked on adjacent levels (the closed loop's `vertical-crossing`):
    /// only level changes could bring one pair into another's, and the three clusters are
    /// small, so they are merged into one that keeps every aircraft's level choices, and the
    /// request is solved whole (before, each kept its pair apart by holding every level).
    #[test]
    fn stacked_crossings_keep_their_level_choices() {
        let mut spec = ConflictSpec {
            aircraft: Vec::new(),
            ..scenario::crossing_flows(2, 1, Noise::NONE)
        };
        for (k, prefix) in ["L", "M", "U"].into_iter().enumerate() {
            let mut pair = shifted(
                &scenario::crossing_flows(2, 1, Noise::NONE),
                0.0,
                0.0,
                prefix,
            );
            for a in &mut pair.aircraft {
                a.altitude_ft = 34_000.0 + 1_000.0 * k as f64;
            }
            spec.aircraft.extend(pair.aircraft);
        }
        spec.levels = Some(crate::model::LevelsSpec {
            min_ft: 30_000.0,
            max_ft: 38_000.0,
            semicircular: false,
        });
        let c = Conflict::new(&spec, &limits()).expect("valid");
        assert!(c.aircraft.iter().all(|a| !a.levels.is_empty()));
        let locked = locked_copy(&c);
        let nominal = Instance::generate(&locked, NOMINAL, &Budget::unlimited()).expect("ok");
        let (held, p) = partition_of(&c, &nominal.separation());
        assert_eq!(p.conflicts.len(), 3, "{:?}", p.conflicts);
        assert_eq!(p.clusters.len(), 1, "{:?}", p.clusters);
        assert_eq!(p.clusters[0].members, (0..6).collect::<Vec<_>>());
        assert!(held.aircraft.iter().all(|a| !a.levels.is_empty()));
    }

    /// Up to 24 aircraft in one cluster, the sector solve is the anytime driver's, unchanged.
    #[test]
    fn one_cluster_is_solved_as_before() {
        let c = Conflict::new(&scenario::roundabout(5, 9, Noise::PAPER), &limits()).expect("valid");
        let run = |sector: bool| {
            let sink = Collect::default();
            let b = Budget::unlimited().with_step_limit(300_000);
            let cfg = AnytimeConfig::default();
            let r = if sector {
                solve_sector(&c, &cfg, &b, &sink)
            } else {
                solve_anytime(&c, &cfg, &b, &sink)
            };
            let imps = sink.improvements();
            (r, imps)
        };
        assert_eq!(run(true), run(false));
    }

    /// All clusters draw on the caller's memory account: under a small one the large rungs
    /// are abandoned (refused charges), the account never goes over its limit, and every
    /// cluster is still resolved on the rungs that fit.
    #[test]
    fn clusters_share_the_memory_account() {
        let c = sector_conflict(100, 3);
        let limit_bytes = 6 << 20;
        let account = Arc::new(MemoryAccount::new(limit_bytes));
        let budget = Budget::unlimited()
            .with_step_limit(300_000)
            .with_memory_account(Arc::clone(&account));
        let sink = Collect::default();
        let out = solve_sector_detailed(&c, &AnytimeConfig::default(), &budget, &sink);
        assert!(out.clusters.len() >= 2, "{:?}", out.partition);
        assert!(account.refusals() > 0);
        assert!(account.peak_bytes() <= limit_bytes);
        assert_eq!(account.used_bytes(), 0);
        assert!(
            out.clusters.iter().all(|o| o.separated),
            "{:?}",
            out.clusters
        );
        assert!(out.result.best.expect("a solution").advisory.separated);
    }

    #[test]
    fn workers_are_shared_out() {
        assert_eq!(split_workers(2, &[3, 9, 2]), vec![1, 1, 1]);
        assert_eq!(split_workers(8, &[3, 9, 2]), vec![3, 3, 2]);
        assert_eq!(split_workers(4, &[5]), vec![4]);
        assert!(split_workers(4, &[]).is_empty());
    }

    /// Prints the partition of dense airway grids (a tool, not a test).
    #[test]
    #[ignore]
    fn explore_dense_partition() {
        for side in [140.0, 160.0, 180.0, 200.0] {
            for seed in 1..3 {
                let mut spec = scenario::airway_grid(200, side, seed, Noise::PAPER);
                spec.levels = Some(crate::model::LevelsSpec::default());
                let c = Conflict::new(&spec, &limits()).expect("valid");
                let t0 = std::time::Instant::now();
                let p = partition(&c, &Budget::unlimited())
                    .expect("runs")
                    .expect("nominal");
                let mut sizes: Vec<usize> = p.clusters.iter().map(|c| c.members.len()).collect();
                sizes.sort_unstable_by(|a, b| b.cmp(a));
                let widths: Vec<f64> = p
                    .corridor_nm
                    .iter()
                    .flatten()
                    .map(|w| w.iter().copied().fold(f64::INFINITY, f64::min))
                    .collect();
                let min_w = widths.iter().copied().fold(f64::INFINITY, f64::min);
                let nb: usize = p
                    .clusters
                    .iter()
                    .map(|c| c.neighbours.len())
                    .max()
                    .unwrap_or(0);
                let mut uf = UnionFind::new(c.aircraft.len());
                for &[i, j] in &p.conflicts {
                    uf.union(i, j);
                }
                let mut comp = std::collections::BTreeMap::<usize, usize>::new();
                for &[i, _] in &p.conflicts {
                    comp.entry(uf.find(i)).or_default();
                }
                let mut csz: Vec<usize> = comp
                    .keys()
                    .map(|&r| (0..c.aircraft.len()).filter(|&i| uf.find(i) == r).count())
                    .collect();
                csz.sort_unstable_by(|a, b| b.cmp(a));
                let firsts: Vec<f64> = p
                    .clusters
                    .iter()
                    .map(|c| c.first_loss_s.round())
                    .take(4)
                    .collect();
                println!("  components {csz:?} first losses {firsts:?}");
                println!(
                    "side {side} seed {seed}: {} conflicts, {} clusters {sizes:?}, {} bounded (min {min_w:.1} NM), max neighbours {nb}, {:?}",
                    p.conflicts.len(),
                    p.clusters.len(),
                    widths.len(),
                    t0.elapsed()
                );
            }
        }
    }

    /// The dense grids' clusters as merging by reach (before corridors) made them: two
    /// clusters joined whenever their movers' reach regions can meet (a tool).
    #[test]
    #[ignore]
    fn explore_merging_by_reach() {
        for side in [240.0, 180.0, 140.0] {
            let mut spec = scenario::airway_grid(200, side, 1, Noise::PAPER);
            spec.levels = Some(crate::model::LevelsSpec::default());
            let c = Conflict::new(&spec, &limits()).expect("valid");
            let locked = locked_copy(&c);
            let nominal = Instance::generate(&locked, NOMINAL, &Budget::unlimited()).expect("ok");
            let sep = nominal.separation();
            let (_, p) = partition_of(&c, &sep);
            let reach = ReachGrid::new(&c, &sep);
            let mut uf = UnionFind::new(c.aircraft.len());
            for &[i, j] in &p.conflicts {
                uf.union(i, j);
            }
            let movers: Vec<usize> = p.clusters.iter().flat_map(|c| c.members.clone()).collect();
            for (k, &a) in movers.iter().enumerate() {
                for &b in &movers[k + 1..] {
                    if !reach.corridor_room_nm(a, b).is_empty() {
                        uf.union(a, b);
                    }
                }
            }
            let mut sizes = std::collections::BTreeMap::<usize, usize>::new();
            for &a in &movers {
                *sizes.entry(uf.find(a)).or_default() += 1;
            }
            let mut sizes: Vec<usize> = sizes.into_values().collect();
            sizes.sort_unstable_by(|a, b| b.cmp(a));
            println!(
                "side {side}: merging by reach: {sizes:?}; with corridors: {:?}",
                p.clusters
                    .iter()
                    .map(|c| c.members.len())
                    .collect::<Vec<_>>()
            );
        }
    }

    /// Solves each cluster of a dense grid with and without its corridors (a tool).
    #[test]
    #[ignore]
    fn explore_corridor_cost() {
        let side = 180.0;
        let mut spec = scenario::airway_grid(200, side, 1, Noise::PAPER);
        spec.levels = Some(crate::model::LevelsSpec::default());
        let c = Conflict::new(&spec, &limits()).expect("valid");
        let locked = locked_copy(&c);
        let nominal = Instance::generate(&locked, NOMINAL, &Budget::unlimited()).expect("ok");
        let (held, p) = partition_of(&c, &nominal.separation());
        for (k, cl) in p.clusters.iter().enumerate() {
            let (sub, _) = cluster_conflict(&held, cl, &p);
            let mut free = sub.clone();
            for a in &mut free.aircraft {
                a.corridor = None;
            }
            let run = |conf: &Conflict| {
                let b = Budget::unlimited().with_timeout(std::time::Duration::from_secs(3));
                let r = solve_anytime(conf, &small(6, 1), &b, &Collect::default());
                r.best
                    .map(|b| (b.advisory.separated, b.advisory.extra_fuel_kg.round()))
            };
            let widths: Vec<f64> = cl
                .members
                .iter()
                .filter_map(|&i| p.corridor_nm[i].as_ref())
                .map(|w| w.iter().copied().fold(f64::INFINITY, f64::min))
                .collect();
            println!(
                "cluster {k}: {} members, widths {widths:.1?}: corridor {:?} free {:?}",
                cl.members.len(),
                run(&sub),
                run(&free)
            );
        }
    }

    /// Prints the partition of the benchmark's sectors (a tool, not a test).
    #[test]
    #[ignore]
    fn explore_partition() {
        for seed in 1..4 {
            let c = sector_conflict(200, seed);
            let p = partition(&c, &Budget::unlimited())
                .expect("runs")
                .expect("nominal");
            let sizes: Vec<(usize, usize)> = p
                .clusters
                .iter()
                .map(|c| (c.members.len(), c.neighbours.len()))
                .collect();
            println!(
                "seed {seed}: {} conflicts, clusters {sizes:?}",
                p.conflicts.len()
            );
        }
    }
}
