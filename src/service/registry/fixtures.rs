//! Advisories to push in the registry's tests.

use crate::wire::StreamPolicy;

use crate::wire::{AdvisoryDto, WireTime};
use crate::wire::{AircraftAdvisoryDto, AssumptionsDto, DiscretisationDto, OrderDto};

/// `adv` with one order `in_s` seconds from now.
pub(super) fn ordered(extra_fuel_kg: f64, in_s: f64) -> AdvisoryDto {
    let mut a = adv(extra_fuel_kg);
    let order = OrderDto {
        t_s: in_s,
        at: WireTime::now().plus_s(in_s),
        kind: crate::wire::OrderKindName::Speed,
        turn_direction: None,
        turn_deg: None,
        heading_deg: None,
        speed_kt: Some(440.0),
        speed_change_pct: Some(-2.0),
        waypoint: None,
        level_ft: None,
        vertical_rate_fpm: None,
        text: "AFR123 REDUCE SPEED TO MACH .76".into(),
    };
    a.aircraft.push(AircraftAdvisoryDto {
        callsign: "AFR123".into(),
        performance_model: crate::wire::PerformanceModelDto {
            source: crate::wire::ModelSourceName::Type,
            model: "A320".into(),
            fuel_model: crate::wire::FuelModelName::Tables,
            fuel_source: "openap".into(),
            mass_kg: Some(60_300.0),
            mass_source: Some(crate::wire::MassSourceName::Reference),
        },
        fuel_kg: 1000.0,
        extra_fuel_kg,
        exit_t_s: 600.0,
        orders: vec![order],
        trajectory: Vec::new(),
    });
    a
}

/// The absolute threshold alone (1 kg).
pub(super) const KG_ONLY: StreamPolicy = StreamPolicy {
    min_improvement_kg: 1.0,
    ..StreamPolicy::EVERY
};

pub(super) fn adv(extra_fuel_kg: f64) -> AdvisoryDto {
    adv_proven(extra_fuel_kg, false)
}

pub(super) fn adv_proven(extra_fuel_kg: f64, proven_optimal: bool) -> AdvisoryDto {
    AdvisoryDto {
        seq: 99,
        elapsed_ms: 0,
        emitted_at: WireTime::now(),
        assumptions: AssumptionsDto {
            reaction_s: Some(10.0),
            execution_delay_s: 10.0,
            bank_deg: Some(25.0),
            earliest_order_s: 31.0,
            state_time: WireTime::now(),
        },
        solver: crate::wire::ProducerName::Greedy,
        discretisation: DiscretisationDto {
            segments: 2,
            max_orders: 1,
            granularity: 1,
        },
        proven_optimal,
        cost_g: (extra_fuel_kg * 1000.0).round() as i64,
        total_fuel_kg: 1000.0 + extra_fuel_kg,
        extra_fuel_kg,
        min_separation_nm: Some(5.1),
        min_separation_flown_nm: Some(5.1),
        separated: true,
        losses: Vec::new(),
        aircraft: Vec::new(),
        sector: None,
        alternatives: Vec::new(),
    }
}
