//! Recording a run: time, true pose, odometry pose, wheel speeds, sonar and laser, as CSV.

use std::io::{BufRead, Write};

use crate::error::{Result, SimError};
use crate::robot::Pose;

/// One recorded time step.
#[derive(Debug, Clone, PartialEq)]
pub struct TraceRow {
    /// Time (s).
    pub t: f64,
    /// True pose.
    pub pose: Pose,
    /// Dead-reckoning pose.
    pub odom: Pose,
    /// Wheel speeds (left, right), m/s.
    pub wheels: (f64, f64),
    /// Sonar readings (m).
    pub sonar: Vec<f64>,
    /// Laser readings (m), right to left; may be empty.
    pub laser: Vec<f64>,
}

/// A recorded run with a fixed number of sonar and laser readings per row.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Trace {
    /// Sonar readings per row.
    pub sonars: usize,
    /// Laser readings per row.
    pub beams: usize,
    /// The rows, in time order.
    pub rows: Vec<TraceRow>,
}

const FIXED: [&str; 9] = [
    "t",
    "x",
    "y",
    "theta",
    "odom_x",
    "odom_y",
    "odom_theta",
    "v_left",
    "v_right",
];

impl Trace {
    /// An empty trace for `sonars` sonar and `beams` laser readings per row.
    pub fn new(sonars: usize, beams: usize) -> Self {
        Trace {
            sonars,
            beams,
            rows: Vec::new(),
        }
    }

    /// Appends a row, checking its reading counts.
    pub fn push(&mut self, row: TraceRow) -> Result<()> {
        if row.sonar.len() != self.sonars || row.laser.len() != self.beams {
            return Err(SimError::Dimension {
                what: "trace row readings",
                expected: self.sonars + self.beams,
                got: row.sonar.len() + row.laser.len(),
            });
        }
        self.rows.push(row);
        Ok(())
    }

    /// Writes the trace as CSV with a header row.
    pub fn write_csv(&self, mut w: impl Write) -> std::io::Result<()> {
        let mut head: Vec<String> = FIXED.iter().map(|s| s.to_string()).collect();
        head.extend((0..self.sonars).map(|i| format!("sonar_{i}")));
        head.extend((0..self.beams).map(|i| format!("laser_{i}")));
        writeln!(w, "{}", head.join(","))?;
        let mut line = String::new();
        for r in &self.rows {
            line.clear();
            let fixed = [
                r.t,
                r.pose.x,
                r.pose.y,
                r.pose.theta,
                r.odom.x,
                r.odom.y,
                r.odom.theta,
                r.wheels.0,
                r.wheels.1,
            ];
            for (i, v) in fixed.iter().chain(&r.sonar).chain(&r.laser).enumerate() {
                if i > 0 {
                    line.push(',');
                }
                // `{}` prints the shortest representation that parses back to the same f64.
                line.push_str(&v.to_string());
            }
            writeln!(w, "{line}")?;
        }
        Ok(())
    }

    /// Reads a trace written by [`Trace::write_csv`]; malformed input is an error naming the line.
    pub fn read_csv(r: impl BufRead) -> Result<Trace> {
        let mut lines = r.lines().enumerate();
        let bad = |line: usize, msg: String| SimError::Trace { line, msg };
        let head = match lines.next() {
            Some((_, Ok(h))) => h,
            Some((_, Err(e))) => return Err(bad(1, e.to_string())),
            None => return Err(bad(1, "empty trace".into())),
        };
        let cols: Vec<&str> = head.split(',').map(str::trim).collect();
        if cols.len() < FIXED.len() || cols[..FIXED.len()] != FIXED {
            return Err(bad(
                1,
                format!("header must start with {}", FIXED.join(",")),
            ));
        }
        let rest = &cols[FIXED.len()..];
        let sonars = rest.iter().take_while(|c| c.starts_with("sonar_")).count();
        let beams = rest.len() - sonars;
        for (i, c) in rest[..sonars].iter().enumerate() {
            if *c != format!("sonar_{i}") {
                return Err(bad(1, format!("column `{c}` out of order")));
            }
        }
        for (i, c) in rest[sonars..].iter().enumerate() {
            if *c != format!("laser_{i}") {
                return Err(bad(1, format!("unexpected column `{c}`")));
            }
        }
        let mut trace = Trace::new(sonars, beams);
        for (k, l) in lines {
            let n = k + 1;
            let l = l.map_err(|e| bad(n, e.to_string()))?;
            if l.trim().is_empty() {
                continue;
            }
            let v: Vec<f64> = l
                .split(',')
                .map(|c| {
                    c.trim()
                        .parse::<f64>()
                        .ok()
                        .filter(|x| x.is_finite())
                        .ok_or_else(|| bad(n, format!("`{}` is not a finite number", c.trim())))
                })
                .collect::<Result<_>>()?;
            if v.len() != cols.len() {
                return Err(bad(
                    n,
                    format!("{} fields, header has {}", v.len(), cols.len()),
                ));
            }
            let s0 = FIXED.len();
            trace.rows.push(TraceRow {
                t: v[0],
                pose: Pose::new(v[1], v[2], v[3]),
                odom: Pose::new(v[4], v[5], v[6]),
                wheels: (v[7], v[8]),
                sonar: v[s0..s0 + sonars].to_vec(),
                laser: v[s0 + sonars..].to_vec(),
            });
        }
        Ok(trace)
    }
}
