//! The contract for Python, generated from these Rust types.
//!
//! A foreign plant needs the payload layouts, type names, flag bits, status
//! and event codes, QoS numbers and service names — exactly the facts of
//! this module's siblings. Typed out twice they drift apart silently (a
//! reordered field reads as garbage, not as an error), so the Python package
//! (`python/minmax_mpc_plant/contract.py`) is *generated* by
//! [`python_module`]: field names and offsets come from `offset_of!`, types
//! from the fields' Rust types, type names from the `ZeroCopySend` derive.
//! Each layout is also checked to cover its payload byte for byte, so a
//! field missing from the list below fails the generation rather than
//! shifting the rest.
//!
//! The test `python_module_is_current` fails when the checked-in module
//! differs from what Rust generates; `MMPC_REGENERATE_PYTHON=1 cargo test
//! -p shared --lib python_module` rewrites it.

use super::handshake::{
    plant_kind, PlantReport, ScenarioAnnouncement, CONTRACT_VERSION, FINAL_ANSWER_TIMEOUT_S,
    MODE_LOCKSTEP, MODE_REALTIME, NAME_CAPACITY, PLANT_GRACE_S, REPORT_REFRESH, RUN_ID_CAPACITY,
    STALL_INTERVALS, TIME_TOLERANCE_S,
};
use super::{
    command_status, state_flags, Command, Diagnostics, Event, EventCode, EventLevel, EventSource,
    GroundTruth, Qos, ServiceNames, StateSample, COMMAND_QOS, CONTROL_CAPACITY, DIAGNOSTICS_QOS,
    DISTURBANCE_CAPACITY, EVENTS_QOS, EVENT_TEXT_CAPACITY, GROUND_TRUTH_QOS, HANDSHAKE_QOS,
    STATE_CAPACITY, STATE_QOS,
};
use iceoryx2::prelude::ZeroCopySend;
use std::fmt::Write;
use std::mem::{align_of, offset_of, size_of};
use thiserror::Error;

/// Where the generated module lives, relative to the workspace root.
pub const PYTHON_MODULE_PATH: &str = "python/minmax_mpc_plant/contract.py";

/// The command that rewrites the checked-in module.
pub const REGENERATE_COMMAND: &str =
    "MMPC_REGENERATE_PYTHON=1 cargo test -p shared --lib python_module";

/// A payload whose listed fields do not cover it exactly.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
#[error("{payload}: bytes from offset {offset} are not covered by one listed field (a field is missing, or padding is implicit)")]
pub struct LayoutError {
    /// The payload.
    pub payload: &'static str,
    /// The first uncovered (or doubly covered) byte.
    pub offset: usize,
}

/// A Rust field type with a `ctypes` equivalent.
trait CType {
    fn ctype() -> String;
}

macro_rules! scalar_ctype {
    ($($rust:ty => $c:literal),*) => {
        $(impl CType for $rust { fn ctype() -> String { $c.to_string() } })*
    };
}
scalar_ctype!(u8 => "ctypes.c_uint8", u32 => "ctypes.c_uint32", u64 => "ctypes.c_uint64", f64 => "ctypes.c_double");

impl<T: CType, const N: usize> CType for [T; N] {
    fn ctype() -> String {
        format!("{} * {N}", T::ctype())
    }
}

struct Field {
    name: &'static str,
    offset: usize,
    size: usize,
    ctype: String,
}

fn field<S, T: CType>(name: &'static str, offset: usize, _get: fn(&S) -> &T) -> Field {
    Field {
        name,
        offset,
        size: size_of::<T>(),
        ctype: T::ctype(),
    }
}

struct Layout {
    class: &'static str,
    type_name: &'static str,
    size: usize,
    align: usize,
    fields: Vec<Field>,
}

impl Layout {
    fn new<S: ZeroCopySend>(
        class: &'static str,
        mut fields: Vec<Field>,
    ) -> Result<Self, LayoutError> {
        fields.sort_by_key(|f| f.offset);
        let mut end = 0;
        for f in &fields {
            if f.offset != end {
                return Err(LayoutError {
                    payload: class,
                    offset: end,
                });
            }
            end = f.offset + f.size;
        }
        if end != size_of::<S>() {
            return Err(LayoutError {
                payload: class,
                offset: end,
            });
        }
        Ok(Self {
            class,
            // SAFETY: `type_name` only returns the string given to the derive.
            type_name: unsafe { <S as ZeroCopySend>::type_name() },
            size: size_of::<S>(),
            align: align_of::<S>(),
            fields,
        })
    }
}

/// The layout of `$ty` from its field names alone: offsets, sizes and
/// types are Rust's.
macro_rules! layout {
    ($ty:ident { $($f:ident),* $(,)? }) => {
        Layout::new::<$ty>(
            stringify!($ty),
            vec![$(field::<$ty, _>(stringify!($f), offset_of!($ty, $f), |s: &$ty| &s.$f)),*],
        )
    };
}

fn layouts() -> Result<Vec<Layout>, LayoutError> {
    Ok(vec![
        layout!(StateSample {
            sequence,
            time_s,
            state,
            state_dim,
            flags,
            overruns
        })?,
        layout!(Command {
            answers_sequence,
            control,
            control_dim,
            status,
            compute_time_us,
            command_sequence,
            reason,
            _reserved,
        })?,
        layout!(Diagnostics {
            answers_sequence,
            time_s,
            value,
            value_kaux,
            solve_time_us,
            policy,
            lambda_intervals,
            lambda_row_len,
            control_dim,
            state_dim,
            prediction_len,
            lambda,
            prediction,
            solve_status,
        })?,
        layout!(GroundTruth {
            sequence,
            time_s,
            disturbance,
            disturbance_dim,
            control_dim,
            control_applied,
            running_cost,
        })?,
        layout!(Event {
            time_s,
            sequence,
            source,
            level,
            code,
            text_len,
            text
        })?,
        layout!(ScenarioAnnouncement {
            contract_version,
            mode,
            delta_s,
            t_max_s,
            watchdog_timeout_s,
            state_dim,
            control_dim,
            x0,
            target_eps1,
            target_eps2,
            state_radius,
            d_max,
            control_min,
            control_max,
            prediction_horizon_s,
            formulas,
            run_id_len,
            run_id,
            model,
        })?,
        layout!(PlantReport {
            contract_version,
            mode,
            delta_s,
            x0,
            state_dim,
            kind,
            pid,
            name_len,
            name,
            disturbance,
            watchdog_timeout_s,
        })?,
    ])
}

fn int_class(out: &mut String, name: &str, base: &str, doc: &str, members: &[(&str, u32)]) {
    let _ = writeln!(out, "\n\nclass {name}({base}):\n    \"\"\"{doc}\"\"\"\n");
    for (member, value) in members {
        let _ = writeln!(out, "    {member} = {value}");
    }
}

fn qos_entry(out: &mut String, topic: &str, qos: &Qos) {
    let _ = writeln!(
        out,
        "    \"{topic}\": Qos(history={}, buffer={}, publishers={}, subscribers={}, nodes={}, notifiers={}, listeners={}),",
        qos.history_size,
        qos.subscriber_max_buffer_size,
        qos.max_publishers,
        qos.max_subscribers,
        qos.max_nodes,
        qos.max_notifiers,
        qos.max_listeners
    );
}

/// The Python module: constants, enums and one `ctypes.Structure` per
/// payload, plus `LAYOUT` (size, alignment and offsets as Rust sees them)
/// for the package's own layout test.
pub fn python_module() -> Result<String, LayoutError> {
    let layouts = layouts()?;
    let mut out = String::new();
    let _ = writeln!(
        out,
        "# GENERATED from the Rust contract (shared/src/contract/python.rs). Do not edit.\n\
         # Regenerate: {REGENERATE_COMMAND}\n\
         \"\"\"The run's payloads, codes, QoS and service names, as the Rust side defines them.\"\"\"\n\n\
         import ctypes\n\
         import enum\n\
         from typing import NamedTuple\n"
    );
    for (name, value) in [
        ("CONTRACT_VERSION", CONTRACT_VERSION as usize),
        ("STATE_CAPACITY", STATE_CAPACITY),
        ("CONTROL_CAPACITY", CONTROL_CAPACITY),
        ("DISTURBANCE_CAPACITY", DISTURBANCE_CAPACITY),
        ("EVENT_TEXT_CAPACITY", EVENT_TEXT_CAPACITY),
        ("RUN_ID_CAPACITY", RUN_ID_CAPACITY),
        ("NAME_CAPACITY", NAME_CAPACITY),
        ("BACKPRESSURE_WINDOW", super::backpressure::WINDOW as usize),
    ] {
        let _ = writeln!(out, "{name} = {value}");
    }
    for (name, value) in [
        ("TIME_TOLERANCE_S", TIME_TOLERANCE_S),
        ("PLANT_GRACE_S", PLANT_GRACE_S),
        ("STALL_INTERVALS", STALL_INTERVALS),
        ("FINAL_ANSWER_TIMEOUT_S", FINAL_ANSWER_TIMEOUT_S),
        ("REPORT_REFRESH_S", REPORT_REFRESH.as_secs_f64()),
        (
            "RECORDER_STALL_S",
            super::backpressure::RECORDER_STALL.as_secs_f64(),
        ),
    ] {
        let _ = writeln!(out, "{name} = {value:?}");
    }
    use state_flags as f;
    int_class(
        &mut out,
        "StateFlags",
        "enum.IntFlag",
        "Bits of StateSample.flags.",
        &[
            ("IN_TARGET", f::IN_TARGET),
            ("LEFT_X", f::LEFT_X),
            ("FINAL", f::FINAL),
            ("WATCHDOG", f::WATCHDOG),
            ("STOPPED", f::STOPPED),
            ("LOCKSTEP", f::LOCKSTEP),
            ("TIME_LIMIT", f::TIME_LIMIT),
        ],
    );
    int_class(
        &mut out,
        "CommandStatus",
        "enum.IntEnum",
        "Values of Command.status.",
        &[
            ("APPLY", command_status::APPLY),
            ("STOP", command_status::STOP),
        ],
    );
    int_class(
        &mut out,
        "Mode",
        "enum.IntEnum",
        "Values of the handshake's mode.",
        &[("REALTIME", MODE_REALTIME), ("LOCKSTEP", MODE_LOCKSTEP)],
    );
    int_class(
        &mut out,
        "PlantKind",
        "enum.IntEnum",
        "Values of PlantReport.kind.",
        &[
            ("SIMULATOR", plant_kind::SIMULATOR),
            ("HARDWARE", plant_kind::HARDWARE),
            ("OTHER", plant_kind::OTHER),
        ],
    );
    let upper = |pairs: &mut dyn Iterator<Item = (&'static str, u32)>| -> Vec<(String, u32)> {
        pairs
            .map(|(name, value)| (name.to_uppercase(), value))
            .collect()
    };
    let sources = upper(&mut EventSource::ALL.iter().map(|s| (s.name(), *s as u32)));
    let sources: Vec<(&str, u32)> = sources.iter().map(|(n, v)| (n.as_str(), *v)).collect();
    int_class(
        &mut out,
        "EventSource",
        "enum.IntEnum",
        "Values of Event.source.",
        &sources,
    );
    let levels = upper(&mut EventLevel::ALL.iter().map(|l| (l.name(), *l as u32)));
    let levels: Vec<(&str, u32)> = levels.iter().map(|(n, v)| (n.as_str(), *v)).collect();
    int_class(
        &mut out,
        "EventLevel",
        "enum.IntEnum",
        "Values of Event.level.",
        &levels,
    );
    let codes: Vec<(String, u32)> = EventCode::ALL
        .iter()
        .map(|c| (c.name().to_uppercase(), *c as u32))
        .collect();
    let codes: Vec<(&str, u32)> = codes.iter().map(|(n, v)| (n.as_str(), *v)).collect();
    int_class(
        &mut out,
        "EventCode",
        "enum.IntEnum",
        "Event codes (Event.code); the names are the contract's snake_case names, upper-cased.",
        &codes,
    );
    let refusals: Vec<String> = EventCode::ALL
        .iter()
        .filter(|c| c.is_contract_mismatch())
        .map(|c| format!("EventCode.{}", c.name().to_uppercase()))
        .collect();
    let _ = writeln!(
        out,
        "\n\n# A STOP with one of these reasons: the controller refuses the run (launcher exit {}).\nREFUSAL_CODES = frozenset({{{}}})",
        crate::exit::Exit::ContractMismatch.code(),
        refusals.join(", ")
    );

    let _ = writeln!(
        out,
        "\n\nclass Qos(NamedTuple):\n    \"\"\"The settings every process opens a topic with (open_or_create).\"\"\"\n\n    \
         history: int\n    buffer: int\n    publishers: int\n    subscribers: int\n    nodes: int\n    notifiers: int\n    listeners: int\n\n\nQOS = {{"
    );
    for (topic, qos) in [
        ("state", &STATE_QOS),
        ("command", &COMMAND_QOS),
        ("diagnostics", &DIAGNOSTICS_QOS),
        ("ground_truth", &GROUND_TRUTH_QOS),
        ("events", &EVENTS_QOS),
        ("scenario", &HANDSHAKE_QOS),
        ("plant_report", &HANDSHAKE_QOS),
        ("recorder_progress", &super::RECORDER_PROGRESS_QOS),
    ] {
        qos_entry(&mut out, topic, qos);
    }
    let _ = writeln!(out, "}}");

    // Service names with the run id as a placeholder, from ServiceNames.
    const PLACEHOLDER: &str = "RUNID";
    let names = ServiceNames::new(PLACEHOLDER).map_err(|_| LayoutError {
        payload: "ServiceNames",
        offset: 0,
    })?;
    let _ = writeln!(
        out,
        "\n\ndef service_names(run_id: str) -> dict:\n    \"\"\"The service name of every topic of run `run_id`.\"\"\"\n    return {{"
    );
    for (topic, name) in [
        ("state", &names.state),
        ("command", &names.command),
        ("diagnostics", &names.diagnostics),
        ("ground_truth", &names.ground_truth),
        ("events", &names.events),
        ("scenario", &names.scenario),
        ("plant_report", &names.plant_report),
        ("recorder_progress", &names.recorder_progress),
    ] {
        let (head, tail) = name.split_once(PLACEHOLDER).unwrap_or((name, ""));
        let _ = writeln!(out, "        \"{topic}\": f\"{head}{{run_id}}{tail}\",");
    }
    let _ = writeln!(
        out,
        "    }}\n\n\ndef node_name(run_id: str, role: str) -> str:\n    \"\"\"The iceoryx2 node name liveness and the restart rule look for.\"\"\"\n    return f\"{}/{{run_id}}/{{role}}\"",
        super::SERVICE_ROOT
    );

    for layout in &layouts {
        let _ = writeln!(
            out,
            "\n\nclass {}(ctypes.Structure):\n    \"\"\"{}, {} bytes, alignment {}.\"\"\"\n\n    _fields_ = [",
            layout.class, layout.type_name, layout.size, layout.align
        );
        for f in &layout.fields {
            let _ = writeln!(out, "        (\"{}\", {}),", f.name, f.ctype);
        }
        let _ = writeln!(
            out,
            "    ]\n\n    @staticmethod\n    def type_name() -> str:\n        return \"{}\"",
            layout.type_name
        );
    }

    let _ = writeln!(
        out,
        "\n\n# As Rust lays them out (size, alignment, field offsets); tests/test_contract.py\n# checks that ctypes agrees.\nLAYOUT = {{"
    );
    for layout in &layouts {
        let offsets: Vec<String> = layout
            .fields
            .iter()
            .map(|f| format!("\"{}\": {}", f.name, f.offset))
            .collect();
        let _ = writeln!(
            out,
            "    \"{}\": {{\"size\": {}, \"align\": {}, \"offsets\": {{{}}}}},",
            layout.class,
            layout.size,
            layout.align,
            offsets.join(", ")
        );
    }
    let _ = writeln!(out, "}}");
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn checked_in_path() -> std::path::PathBuf {
        std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("..")
            .join(PYTHON_MODULE_PATH)
    }

    #[test]
    fn python_module_is_current() {
        let generated = python_module().unwrap();
        let path = checked_in_path();
        if std::env::var_os("MMPC_REGENERATE_PYTHON").is_some() {
            std::fs::write(&path, &generated).unwrap();
            return;
        }
        let checked_in = std::fs::read_to_string(&path).unwrap_or_default();
        if checked_in != generated {
            let line = checked_in
                .lines()
                .zip(generated.lines())
                .position(|(a, b)| a != b)
                .map_or_else(
                    || "at the end".to_string(),
                    |i| format!("first at line {}", i + 1),
                );
            panic!(
                "{} differs from what the Rust contract generates ({line}); regenerate it with\n    {REGENERATE_COMMAND}\nand commit it",
                path.display()
            );
        }
    }

    #[test]
    fn a_missing_field_fails_the_generation() {
        let error = layout!(StateSample {
            sequence,
            state,
            state_dim,
            flags,
            overruns
        })
        .err()
        .unwrap();
        assert_eq!(
            error,
            LayoutError {
                payload: "StateSample",
                offset: 8
            }
        );
    }

    #[test]
    fn every_event_code_and_flag_is_exported() {
        let module = python_module().unwrap();
        for code in EventCode::ALL {
            let line = format!("    {} = {}\n", code.name().to_uppercase(), *code as u32);
            assert!(module.contains(&line), "{line}");
        }
        assert!(module.contains("    TIME_LIMIT = 64\n"));
        assert!(module.contains("\"state\": f\"mmpc/{run_id}/plant/state\""));
        assert!(module.contains("(\"state\", ctypes.c_double * 8),"));
    }
}
