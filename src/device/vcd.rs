//! A probe that writes a VCD waveform (IEEE 1364 value change dump) GTKWave opens: per unit
//! its state (3 bits: 0 idle, 1 busy, 2 output full, 3 resource, 4 order) and a `fire` bit
//! (a token accepted: valid and ready high), per FIFO its level, per lane an `active` bit.
//! One time unit is one cycle; only cycles in `[from, to)` are written.

use std::io::Write;

use super::probe::{CycleView, Probe};

/// The VCD writer.
pub struct VcdProbe<W: Write> {
    out: W,
    from: u64,
    to: u64,
    last_state: Vec<u8>,
    last_fire: Vec<bool>,
    last_level: Vec<u32>,
    last_active: Vec<bool>,
    n_units: usize,
    n_fifos: usize,
    started: bool,
    /// The first write error, if any (the device keeps running; the CLI reports it).
    pub error: Option<std::io::Error>,
}

fn id(i: usize) -> String {
    // Printable identifier characters '!'..'~' in base 94.
    let mut s = String::new();
    let mut n = i;
    loop {
        s.push((b'!' + (n % 94) as u8) as char);
        n /= 94;
        if n == 0 {
            break;
        }
    }
    s
}

fn clean(n: &str) -> String {
    n.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect()
}

impl<W: Write> VcdProbe<W> {
    /// A writer of cycles `from..to` to `out`.
    pub fn new(out: W, from: u64, to: u64) -> VcdProbe<W> {
        VcdProbe {
            out,
            from,
            to,
            last_state: Vec::new(),
            last_fire: Vec::new(),
            last_level: Vec::new(),
            last_active: Vec::new(),
            n_units: 0,
            n_fifos: 0,
            started: false,
            error: None,
        }
    }

    fn w(&mut self, s: std::fmt::Arguments) {
        if self.error.is_none() {
            if let Err(e) = self.out.write_fmt(s) {
                self.error = Some(e);
            }
        }
    }

    /// The writer back (flushes).
    pub fn into_inner(mut self) -> W {
        let _ = self.out.flush();
        self.out
    }
}

impl<W: Write> Probe for VcdProbe<W> {
    fn start(&mut self, units: &[String], fifos: &[String], lanes: usize) {
        self.n_units = units.len();
        self.n_fifos = fifos.len();
        self.w(format_args!(
            "$date shadesim $end\n$version shadesim device model $end\n$timescale 1ns $end\n"
        ));
        self.w(format_args!("$scope module device $end\n"));
        for (i, u) in units.iter().enumerate() {
            let n = clean(u);
            self.w(format_args!("$var wire 3 {} {}_state $end\n", id(2 * i), n));
            self.w(format_args!(
                "$var wire 1 {} {}_fire $end\n",
                id(2 * i + 1),
                n
            ));
        }
        let base = 2 * units.len();
        for (i, f) in fifos.iter().enumerate() {
            self.w(format_args!(
                "$var wire 16 {} fifo_{}_level $end\n",
                id(base + i),
                clean(f)
            ));
        }
        let base2 = base + fifos.len();
        for l in 0..lanes {
            self.w(format_args!(
                "$var wire 1 {} lane{}_active $end\n",
                id(base2 + l),
                l
            ));
        }
        self.w(format_args!("$upscope $end\n$enddefinitions $end\n"));
        self.last_state = vec![u8::MAX; units.len()];
        self.last_fire = vec![true; units.len()];
        self.last_level = vec![u32::MAX; fifos.len()];
        self.last_active = vec![true; lanes];
        // Force every value out at the first written cycle.
        for f in self.last_fire.iter_mut() {
            *f = true;
        }
        self.last_active.iter_mut().for_each(|a| *a = true);
        self.started = false;
        let _ = base2;
    }

    fn cycle(&mut self, v: &CycleView) {
        let end = v.cycle + v.repeat;
        if end <= self.from || v.cycle >= self.to {
            return;
        }
        let t = v.cycle.max(self.from);
        let first = !self.started;
        self.w(format_args!("#{t}\n"));
        if first {
            self.w(format_args!("$dumpvars\n"));
        }
        for i in 0..self.n_units {
            let s = v.states[i];
            if first || s != self.last_state[i] {
                self.w(format_args!("b{:b} {}\n", s, id(2 * i)));
                self.last_state[i] = s;
            }
            // A jump's later cycles carry no handshake.
            let f = v.fired[i] && t == v.cycle;
            if first || f != self.last_fire[i] {
                self.w(format_args!("{}{}\n", f as u8, id(2 * i + 1)));
                self.last_fire[i] = f;
            }
        }
        let base = 2 * self.n_units;
        for (i, &l) in v.fifo_levels.iter().enumerate() {
            if first || l != self.last_level[i] {
                self.w(format_args!("b{:b} {}\n", l, id(base + i)));
                self.last_level[i] = l;
            }
        }
        let base2 = base + self.n_fifos;
        for (l, &a) in v.lane_active.iter().enumerate() {
            if first || a != self.last_active[l] {
                self.w(format_args!("{}{}\n", a as u8, id(base2 + l)));
                self.last_active[l] = a;
            }
        }
        if first {
            self.w(format_args!("$end\n"));
            self.started = true;
        }
        // A fire lasts one cycle: drop it at the next cycle even if nothing else changes.
        if v.fired.iter().any(|&f| f) && v.repeat > 1 && t + 1 < self.to {
            self.w(format_args!("#{}\n", t + 1));
            for i in 0..self.n_units {
                if self.last_fire[i] {
                    self.w(format_args!("0{}\n", id(2 * i + 1)));
                    self.last_fire[i] = false;
                }
            }
        }
    }

    fn finish(&mut self, cycles: u64) {
        let t = cycles.min(self.to).max(self.from);
        self.w(format_args!("#{t}\n"));
        let _ = self.out.flush();
    }
}
