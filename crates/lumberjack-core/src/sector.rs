//! A whole sector in one request: split the traffic into independent clusters, solve them
//! concurrently under the one budget with the anytime driver ([`crate::anytime`]), and stream
//! whole-sector advisories through the caller's [`Sink`].
//!
//! **What it may not touch.** An aircraft in no conflict is never moved: it flies its
//! nominal trajectory (the one it flies as locked traffic: its route at its exit speed, or
//! its heading held) and gets no orders. The module does no I/O, spawns nothing but scoped
//! threads, and reads the clock only through [`Budget`]; it calls the anytime driver and
//! never its internals.
//!
//! **How the split stays safe.** The conflicts are the pairs whose nominal trajectories the
//! exact 3-D check ([`Separation`], at the solver's minima) finds in loss; conflicting
//! aircraft are joined into clusters. A cluster's manoeuvrable aircraft must stay separated
//! from everybody, and three arguments cover everybody:
//! - *inside its instance*: the cluster is solved as one conflict holding its members and,
//!   locked on their nominal trajectories, its *neighbours*: every other aircraft (not
//!   manoeuvring in another cluster) whose nominal trajectory can come within the minimum of
//!   where a member can be. The search separates the members from them exactly.
//! - *aircraft out of reach*: separated by the reach bound below, whatever the member flies.
//! - *other clusters' manoeuvring aircraft*: two clusters whose reach regions can meet are
//!   merged into one, so the clusters solved apart can never come within the minimum.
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
//! nominal trajectories' own buffers, when larger). Vertically, the profile depends on time only (no vertical orders), so
//! two aircraft whose level bands stay the minimum apart never interact, whatever they fly.
//!
//! **The stream.** Each cluster runs [`solve_anytime`] on its own instance; the cluster's
//! sink records its best, and once every cluster has one, the whole-sector advisory (every
//! cluster's best, the nominal trajectory of everybody else; its separation figures over
//! every pair) is pushed when it is news: a lower total cost, the same one now proven
//! optimal by every cluster, or any change while some cluster only has a best effort. The
//! total is the sum of the clusters' bests, each of which never rises, so it never rises.
//! Pushes are coalesced: while one is being pushed, later improvements wait for the next,
//! so a slow sink never holds up the searches but the pushing thread.
//!
//! A conflict of at most [`SINGLE_CLUSTER_MAX_AIRCRAFT`] aircraft with at most one cluster
//! is solved exactly as before, by [`solve_anytime`] on the whole request.

use std::cmp::Reverse;
use std::sync::{Arc, Mutex};

use crate::advisory::{Advisory, AircraftAdvisory, Breakpoint, Loss};
use crate::anytime::{
    solve_anytime, AnytimeConfig, AnytimeResult, DriverStop, Improvement, Phase, Producer,
    Progress, RungSolver, Sink,
};
use crate::geometry::{direction_of_heading, PointNm};
use crate::instance::Instance;
use crate::model::{Aircraft, Conflict};
use crate::search::budget::MemoryAccount;
use crate::search::{Budget, StopReason};
use crate::separation::{self, Separation};
use crate::trajectory::generate::MAX_PLAN_BUFFER_NM;
use crate::trajectory::{Discretisation, Leg, TrajectoryRef, VerticalBand};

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
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Cluster {
    /// Aircraft in conflict (sector indices, ascending); the manoeuvrable ones may move.
    pub members: Vec<usize>,
    /// Aircraft in no conflict of the cluster, within reach of a manoeuvrable member:
    /// locked on their nominal trajectories in the cluster's instance.
    pub neighbours: Vec<usize>,
}

/// The conflicts of a sector's nominal trajectories and the clusters they form.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Partition {
    /// Pairs in loss of separation on their nominal trajectories, lower index first.
    pub conflicts: Vec<[usize; 2]>,
    /// Ordered by their first member.
    pub clusters: Vec<Cluster>,
}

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
    let whole = || SectorResult {
        result: solve_anytime(conflict, cfg, budget, sink),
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
    let partition = partition_of(conflict, &nominal.separation());
    if conflict.aircraft.len() <= SINGLE_CLUSTER_MAX_AIRCRAFT && partition.clusters.len() <= 1 {
        return whole();
    }
    let sector = Sector::new(conflict, &nominal, &partition, cfg, sink);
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
    Ok(Some(partition_of(conflict, &nominal.separation())))
}

fn partition_of(conflict: &Conflict, nominal: &Separation<'_>) -> Partition {
    let n = conflict.aircraft.len();
    let mut conflicts = Vec::new();
    for i in 0..n {
        for j in (i + 1)..n {
            if nominal.interacts(i, j) && !nominal.compatible(i, 0, j, 0) {
                conflicts.push([i, j]);
            }
        }
    }
    let mut sets = UnionFind::new(n);
    let mut in_conflict = vec![false; n];
    for &[i, j] in &conflicts {
        sets.union(i, j);
        in_conflict[i] = true;
        in_conflict[j] = true;
    }
    let reach = ReachGrid::new(conflict, nominal);
    let movers: Vec<usize> = (0..n)
        .filter(|&i| in_conflict[i] && conflict.aircraft[i].manoeuvrable)
        .collect();
    for (k, &a) in movers.iter().enumerate() {
        for &c in &movers[k + 1..] {
            if sets.find(a) != sets.find(c) && reach.regions_meet(a, c) {
                sets.union(a, c);
            }
        }
    }
    let mut clusters: Vec<Cluster> = Vec::new();
    let mut cluster_of_root = vec![usize::MAX; n];
    for i in (0..n).filter(|&i| in_conflict[i]) {
        let root = sets.find(i);
        if cluster_of_root[root] == usize::MAX {
            cluster_of_root[root] = clusters.len();
            clusters.push(Cluster {
                members: Vec::new(),
                neighbours: Vec::new(),
            });
        }
        clusters[cluster_of_root[root]].members.push(i);
    }
    let is_mover = |b: usize| in_conflict[b] && conflict.aircraft[b].manoeuvrable;
    for cluster in &mut clusters {
        let own_movers: Vec<usize> = cluster
            .members
            .iter()
            .copied()
            .filter(|&a| is_mover(a))
            .collect();
        cluster.neighbours = (0..n)
            .filter(|&b| !is_mover(b) && !cluster.members.contains(&b))
            .filter(|&b| own_movers.iter().any(|&a| reach.reaches_nominal(a, b)))
            .collect();
    }
    Partition {
        conflicts,
        clusters,
    }
}

/// Disjoint sets of aircraft.
struct UnionFind {
    parent: Vec<usize>,
}

impl UnionFind {
    fn new(n: usize) -> Self {
        Self {
            parent: (0..n).collect(),
        }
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
        let (lo, hi) = (a.min(b), a.max(b));
        self.parent[hi] = lo;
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
    sep_nm: f64,
    vertical_ft: f64,
    /// `room_nm[i]`: the largest buffer a trajectory of `i` may keep (its nominal
    /// trajectory's, or [`MAX_PLAN_BUFFER_NM`] for any other): separation adds both.
    room_nm: Vec<f64>,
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
        Self {
            conflict,
            reach,
            nominal: positions,
            nominal_exit_s: (0..n).map(|i| nominal.set(i).t_exit_s[0]).collect(),
            sep_nm: nominal.separation_nm(),
            vertical_ft: nominal.vertical_ft(),
            room_nm: (0..n)
                .map(|i| {
                    let legs = nominal.set(i).legs_of(0);
                    legs.iter()
                        .map(|l| l.buffer_nm)
                        .fold(MAX_PLAN_BUFFER_NM, f64::max)
                })
                .collect(),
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

    /// What a gap must be at a grid time so that it stays above the minimum until the next.
    fn threshold_nm(&self, a: usize, b: usize) -> f64 {
        let v = self.reach[a].speed_nm_per_s + self.reach[b].speed_nm_per_s;
        self.sep_nm + v * REACH_STEP_S + self.room_nm[a] + self.room_nm[b]
    }

    /// False when no trajectory of the manoeuvrable `a` can come within the minimum of the
    /// nominal trajectory of `b`.
    fn reaches_nominal(&self, a: usize, b: usize) -> bool {
        if self.levels_apart(a, b) {
            return false;
        }
        let threshold = self.threshold_nm(a, b);
        let r = &self.reach[a];
        let samples = self.samples_until(r.due_s.max(self.nominal_exit_s[b]));
        self.nominal[b][..samples]
            .iter()
            .enumerate()
            .any(|(k, &p)| {
                let t = k as f64 * REACH_STEP_S;
                r.discs(t)
                    .iter()
                    .all(|&(c, radius)| (p - c).norm() - radius < threshold)
            })
    }

    /// False when no trajectory of `a` can come within the minimum of any of `c` (both
    /// manoeuvrable).
    fn regions_meet(&self, a: usize, c: usize) -> bool {
        if self.levels_apart(a, c) {
            return false;
        }
        let threshold = self.threshold_nm(a, c);
        let (ra, rc) = (&self.reach[a], &self.reach[c]);
        (0..self.samples_until(ra.due_s.max(rc.due_s))).any(|k| {
            let t = k as f64 * REACH_STEP_S;
            let (da, dc) = (ra.discs(t), rc.discs(t));
            da.iter().all(|&(ca, r_a)| {
                dc.iter()
                    .all(|&(cc, r_c)| (ca - cc).norm() - r_a - r_c < threshold)
            })
        })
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
    workers: usize,
}

/// The conflict of one cluster: its members as requested, its neighbours locked, in sector
/// order.
fn cluster_conflict(conflict: &Conflict, cluster: &Cluster) -> (Conflict, Vec<usize>) {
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

/// What a whole-sector push was, to decide whether the next one is news.
#[derive(Debug, Clone, Copy)]
struct Pushed {
    cost_g: i64,
    separated: bool,
    proven_optimal: bool,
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
    bests: Vec<Arc<Improvement>>,
    trigger: usize,
    pushed: Pushed,
}

/// The nominal side of the sector: everybody's nominal trajectory and advisory.
struct NominalSide<'i> {
    instance: &'i Instance<'i>,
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
    nominal: NominalSide<'a>,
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
        let weights: Vec<usize> = partition.clusters.iter().map(|c| c.members.len()).collect();
        let plans = partition
            .clusters
            .iter()
            .zip(split_workers(cfg.workers.max(1), &weights))
            .map(|(c, workers)| {
                let (sub, map) = cluster_conflict(conflict, c);
                Plan {
                    cluster: c.clone(),
                    conflict: sub,
                    map,
                    neighbours_g: c.neighbours.iter().map(|&j| cost_g[j]).sum(),
                    workers,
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
            nominal: NominalSide {
                instance: nominal,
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

    /// Solves every cluster: concurrently, each on its own budget drawing on one memory
    /// account, under the caller's deadline and cancel flag. Under a step budget the
    /// clusters run one after the other (each with the whole step budget), so that the
    /// stream is deterministic.
    fn run(&self, budget: &Budget) -> Vec<DriverStop> {
        if self.plans.is_empty() {
            self.push_direct();
            return Vec::new();
        }
        let account = budget
            .memory_account()
            .cloned()
            .unwrap_or_else(|| Arc::new(MemoryAccount::new(budget.memory_limit_bytes)));
        let solve = |k: usize| {
            let plan = &self.plans[k];
            let cfg = AnytimeConfig {
                ladder: self.ladder.clone(),
                workers: plan.workers,
                rung_solver: self.rung_solver,
            };
            let sink = ClusterSink { sector: self, k };
            let b = cluster_budget(budget, &account);
            solve_anytime(&plan.conflict, &cfg, &b, &sink).stop
        };
        if budget.has_step_limit() {
            return (0..self.plans.len()).map(solve).collect();
        }
        std::thread::scope(|scope| {
            let handles: Vec<_> = (0..self.plans.len())
                .map(|k| scope.spawn(move || solve(k)))
                .collect();
            handles
                .into_iter()
                .map(|h| h.join().unwrap_or_else(|p| std::panic::resume_unwind(p)))
                .collect()
        })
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
        };
        if let Ok(_pushing) = self.push.lock() {
            self.sink.improvement(&imp);
        }
        if let Ok(mut st) = self.state.lock() {
            st.pushed += 1;
            st.best = Some(imp);
        }
    }

    /// A cluster's new best: recorded, and pushed as a whole-sector advisory when it is news.
    fn improved(&self, k: usize, imp: &Improvement) {
        if let Ok(mut st) = self.state.lock() {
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

    /// The next whole-sector advisory to push, if the clusters' bests make news.
    fn take(&self) -> Option<Snapshot> {
        let mut st = self.state.lock().ok()?;
        if !st.dirty {
            return None;
        }
        st.dirty = false;
        let bests: Vec<Arc<Improvement>> = st.bests.iter().cloned().collect::<Option<_>>()?;
        let members_g: i64 = bests
            .iter()
            .zip(&self.plans)
            .map(|(b, p)| b.cost_g - p.neighbours_g)
            .sum();
        let now = Pushed {
            cost_g: members_g + self.still_g,
            separated: bests.iter().all(|b| b.advisory.separated),
            proven_optimal: bests.iter().all(|b| b.proven_optimal),
        };
        let news = match st.last {
            None => true,
            Some(last) => match (last.separated, now.separated) {
                (true, true) => {
                    now.cost_g < last.cost_g
                        || (now.cost_g == last.cost_g && now.proven_optimal && !last.proven_optimal)
                }
                (true, false) => false,
                (false, _) => true,
            },
        };
        if !news {
            return None;
        }
        st.last = Some(now);
        Some(Snapshot {
            bests,
            trigger: st.trigger,
            pushed: now,
        })
    }

    /// Builds and pushes one whole-sector advisory (the caller holds `push`).
    fn emit(&self, snapshot: &Snapshot) {
        let by = &snapshot.bests[snapshot.trigger];
        let imp = Improvement {
            producer: by.producer,
            discretisation: by.discretisation,
            proven_optimal: snapshot.pushed.proven_optimal,
            cost_g: snapshot.pushed.cost_g,
            advisory: self.compose(&snapshot.bests),
        };
        self.sink.improvement(&imp);
        if let Ok(mut st) = self.state.lock() {
            st.pushed += 1;
            st.best = Some(imp);
        }
    }

    /// The whole-sector advisory: each member as its cluster's best flies it, everybody
    /// else on the nominal trajectory; the separation figures over every pair.
    fn compose(&self, bests: &[Arc<Improvement>]) -> Advisory {
        let mut aircraft: Vec<AircraftAdvisory> = self.nominal.advisory.aircraft.clone();
        let mut moved: Vec<Option<Vec<Leg>>> = vec![None; aircraft.len()];
        for (k, (plan, best)) in self.plans.iter().zip(bests).enumerate() {
            for (pos, &i) in plan.map.iter().enumerate() {
                if self.member_of[i] == Some(k) {
                    let a = &best.advisory.aircraft[pos];
                    moved[i] = Some(legs_of(&a.trajectory));
                    aircraft[i] = a.clone();
                }
            }
        }
        let ((min_separation_nm, min_separation_flown_nm), losses) =
            self.separation_of(&aircraft, &moved);
        Advisory {
            total_fuel_kg: aircraft.iter().map(|a| a.fuel_kg).sum(),
            extra_fuel_kg: aircraft.iter().map(|a| a.extra_fuel_kg).sum(),
            aircraft,
            min_separation_nm,
            min_separation_flown_nm,
            separated: losses.is_empty(),
            losses,
        }
    }

    /// The smallest distance (planned, and as flown: less the buffers) and the losses at the
    /// conflict's own minima, over every pair (as [`crate::advisory`] reports them): pairs of
    /// unmoved aircraft from the nominal side, the others on the members' trajectories, read
    /// back from their breakpoints.
    fn separation_of(
        &self,
        aircraft: &[AircraftAdvisory],
        moved: &[Option<Vec<Leg>>],
    ) -> (MinNm, Vec<Loss>) {
        let minima = self.conflict.separation;
        let sets = self.nominal.instance.sets();
        let trajectory = |i: usize| match &moved[i] {
            Some(legs) => TrajectoryRef {
                legs,
                orders: &[],
                t_exit_s: aircraft[i].exit_t_s,
                fuel_kg: aircraft[i].fuel_kg,
            },
            None => sets[i].get(0),
        };
        let (mut min_nm, mut flown_nm) = self.nominal.still_min_nm;
        let mut losses = Vec::new();
        let n = aircraft.len();
        for i in 0..n {
            for j in (i + 1)..n {
                if (moved[i].is_none() && moved[j].is_none())
                    || self.conflict.vertically_separated(i, j)
                {
                    continue;
                }
                let (a, b) = (trajectory(i), trajectory(j));
                let d = separation::min_distance_nm(a, b, minima.vertical_ft);
                if d.is_finite() {
                    min_nm = Some(min_nm.map_or(d, |m| m.min(d)));
                }
                let flown = separation::min_flown_distance_nm(a, b, minima.vertical_ft);
                if flown.is_finite() {
                    flown_nm = Some(flown_nm.map_or(flown, |m| m.min(flown)));
                }
                if flown < minima.horizontal_nm {
                    let pair = [i, j];
                    losses.extend(separation::losses(a, b, minima).into_iter().map(|w| Loss {
                        pair,
                        from_s: w.from_s,
                        to_s: w.to_s,
                        min_separation_nm: w.min_nm,
                    }));
                }
            }
        }
        ((min_nm, flown_nm), losses)
    }

    fn progress(&self, p: &Progress) {
        // A rung's bound is a cluster's, not the sector's: it is left out.
        if p.phase == Phase::Bounded {
            return;
        }
        if let Ok(_pushing) = self.push.lock() {
            self.sink.progress(&Progress {
                bound: None,
                ..p.clone()
            });
        }
    }

    /// The driver's result from the clusters' ends.
    fn finish(self, partition: Partition, stops: Vec<DriverStop>) -> SectorResult {
        let st = self.state.into_inner().unwrap_or_default();
        let clusters: Vec<ClusterOutcome> = self
            .plans
            .iter()
            .zip(&stops)
            .zip(&st.bests)
            .map(|((plan, &stop), best)| ClusterOutcome {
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

/// A cluster's sink: its improvements go to the sector's stream.
struct ClusterSink<'s, 'a> {
    sector: &'s Sector<'a>,
    k: usize,
}

impl Sink for ClusterSink<'_, '_> {
    fn improvement(&self, improvement: &Improvement) {
        self.sector.improved(self.k, improvement);
    }

    fn progress(&self, progress: &Progress) {
        self.sector.progress(progress);
    }
}

/// The legs an advisory's breakpoints describe (the wire's motion rule: heading held, true
/// airspeed linear to the next point, the wind of the leg added, altitude linear): the
/// solver's own legs, up to rounding.
fn legs_of(points: &[Breakpoint]) -> Vec<Leg> {
    points
        .iter()
        .enumerate()
        .map(|(k, p)| {
            let a_kt_per_s = match points.get(k + 1) {
                Some(next) if next.t_s > p.t_s => (next.speed_kt - p.speed_kt) / (next.t_s - p.t_s),
                _ => 0.0,
            };
            let dir = direction_of_heading(p.heading_deg);
            let ground = direction_of_heading(p.track_deg).into_inner() * p.ground_speed_kt;
            Leg {
                t0_s: p.t_s,
                start: p.position,
                dir,
                v0_kt: p.speed_kt,
                a_kt_per_s,
                wind_kt: ground - dir.into_inner() * p.speed_kt,
                alt_ft: p.alt_ft,
                rate_fpm: p.vertical_rate_fpm,
                buffer_nm: p.buffer_nm,
                band: p
                    .vertical_band_ft
                    .map_or(VerticalBand::NONE, |(lo, hi)| VerticalBand::between(lo, hi)),
            }
        })
        .collect()
}

/// The smallest distances, planned and as flown; `None` when no pair is ever vertically
/// close.
type MinNm = (Option<f64>, Option<f64>);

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
    use crate::anytime::default_ladder;
    use crate::geometry::VectorNm;
    use crate::model::{ConflictSpec, Limits, Position};
    use crate::scenario::{self, Noise};
    use crate::trajectory::generate;

    #[derive(Default)]
    struct Collect(Mutex<Vec<Improvement>>);

    impl Sink for Collect {
        fn improvement(&self, i: &Improvement) {
            self.0.lock().expect("lock").push(i.clone());
        }
    }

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
        let imps = sink.0.lock().expect("lock");
        assert!(!imps.is_empty());
        let nominal = {
            let locked = locked_copy(&c);
            let i = Instance::generate(&locked, NOMINAL, &Budget::unlimited()).expect("ok");
            i.advisory(&[0; 5])
        };
        for imp in imps.iter() {
            assert!(imp.advisory.separated);
            assert_eq!(imp.advisory.aircraft[2], nominal.aircraft[2]);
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
            let imps = sink.0.lock().expect("lock");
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
            let imps = sink.0.into_inner().expect("lock");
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
