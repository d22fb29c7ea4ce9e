//! A bounded-size record of every unit's state over cycles: the VCD's unit states, binned.
//!
//! The viewer draws it as a strip chart. A VCD of a whole frame is millions of changes; this
//! probe keeps at most `max_buckets` bins per unit however long the run is: when the bins run
//! out, neighbouring bins merge and the bin width doubles, so the record of a run is the same
//! whatever its length was known to be in advance (deterministic, no second pass).

use super::probe::{CycleView, Probe};
use super::N_STATES;

/// Per unit and bin: the cycles spent in each state (`ST_*` order).
#[derive(Debug, Clone)]
pub struct TimelineProbe {
    /// First cycle recorded.
    pub from: u64,
    /// Cycles at or after this are not recorded.
    pub to: u64,
    /// Cycles per bin (a power of two).
    pub bin_cycles: u64,
    /// Unit names, as the device reports them.
    pub units: Vec<String>,
    /// `bins[b][u][s]`: cycles unit `u` spent in state `s` during bin `b`.
    pub bins: Vec<Vec<[u64; N_STATES]>>,
    /// Largest number of bins kept.
    max_bins: usize,
    /// Last cycle seen (+1), for the run's length.
    pub end: u64,
}

impl TimelineProbe {
    /// Records cycles `from..to` into at most `max_bins` bins (at least 2).
    pub fn new(from: u64, to: u64, max_bins: usize) -> TimelineProbe {
        TimelineProbe {
            from,
            to,
            bin_cycles: 1,
            units: Vec::new(),
            bins: Vec::new(),
            max_bins: max_bins.max(2),
            end: 0,
        }
    }

    /// Halves the number of bins by merging neighbours.
    fn coarsen(&mut self) {
        let old = std::mem::take(&mut self.bins);
        let mut it = old.into_iter();
        while let Some(mut a) = it.next() {
            if let Some(b) = it.next() {
                for (x, y) in a.iter_mut().zip(b) {
                    for s in 0..N_STATES {
                        x[s] += y[s];
                    }
                }
            }
            self.bins.push(a);
        }
        self.bin_cycles *= 2;
    }

    /// Adds `count` cycles starting at `cycle` in which every unit held `states`.
    fn add(&mut self, cycle: u64, count: u64, states: &[u8]) {
        let mut c = cycle.max(self.from);
        let end = (cycle + count).min(self.to);
        while c < end {
            let mut b = ((c - self.from) / self.bin_cycles) as usize;
            while b >= self.max_bins {
                self.coarsen();
                b = ((c - self.from) / self.bin_cycles) as usize;
            }
            while self.bins.len() <= b {
                self.bins.push(vec![[0; N_STATES]; self.units.len()]);
            }
            let bin_end = self.from + (b as u64 + 1) * self.bin_cycles;
            let n = end.min(bin_end) - c;
            for (u, &s) in states.iter().enumerate().take(self.units.len()) {
                self.bins[b][u][(s as usize).min(N_STATES - 1)] += n;
            }
            c += n;
        }
    }
}

impl Probe for TimelineProbe {
    fn start(&mut self, units: &[String], _fifos: &[String], _lanes: usize) {
        self.units = units.to_vec();
    }

    fn cycle(&mut self, v: &CycleView) {
        let r = v.repeat.max(1);
        self.end = self.end.max(v.cycle + r);
        self.add(v.cycle, r, v.states);
    }

    fn finish(&mut self, cycles: u64) {
        self.end = self.end.max(cycles);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bins_merge_and_keep_every_cycle() {
        let mut t = TimelineProbe::new(0, u64::MAX, 4);
        t.start(&["a".into(), "b".into()], &[], 1);
        for c in 0..10u64 {
            let st = [(c % 2) as u8, 1];
            t.cycle(&CycleView {
                cycle: c,
                repeat: 1,
                states: &st,
                fired: &[false, false],
                fifo_levels: &[],
                lane_active: &[],
            });
        }
        assert!(t.bins.len() <= 4);
        assert_eq!(t.bin_cycles, 4);
        let total: u64 = t.bins.iter().map(|b| b[0].iter().sum::<u64>()).sum();
        assert_eq!(total, 10);
        let busy_b: u64 = t.bins.iter().map(|b| b[1][1]).sum();
        assert_eq!(busy_b, 10);
        let busy_a: u64 = t.bins.iter().map(|b| b[0][1]).sum();
        assert_eq!(busy_a, 5);
    }

    #[test]
    fn window_and_repeats() {
        let mut t = TimelineProbe::new(5, 15, 100);
        t.start(&["a".into()], &[], 1);
        t.cycle(&CycleView {
            cycle: 0,
            repeat: 20,
            states: &[1],
            fired: &[false],
            fifo_levels: &[],
            lane_active: &[],
        });
        let total: u64 = t.bins.iter().map(|b| b[0][1]).sum();
        assert_eq!(total, 10);
        assert_eq!(t.end, 20);
    }
}
