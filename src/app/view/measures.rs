//! The figures behind the stats panel: frames per second and CPU milliseconds over the
//! last second, the GPU time of each pass from the renderer's timestamp queries, and
//! those times for the last few hundred frames (the frame-time graph).
use crate::gpu::{vk, PassTiming};
use crate::lightwave::renderer::{pass, FrameReport};
use std::collections::VecDeque;
use std::time::{Duration, Instant};

/// The figures behind the stats panel.
#[derive(Default)]
pub struct Measures {
    /// When each frame of about the last second was presented, and its CPU ms.
    frames: VecDeque<(Instant, f64)>,
    /// The last GPU time of each pass (in the renderer's order), and whether it ran in
    /// the last frame measured.
    pub passes: Vec<(PassTiming, bool)>,
    /// The renderer's own CPU time for its last finished frame.
    pub renderer_cpu_ms: f64,
    /// Each of the last [`HISTORY_FRAMES`] measured frames: the GPU ms of every pass in
    /// `pass::ALL`'s order (0 for a pass the frame did not run), oldest first.
    pub history: VecDeque<[f32; pass::ALL.len()]>,
}

/// How many frames the frame-time graph shows.
pub const HISTORY_FRAMES: usize = 300;

impl Measures {
    pub fn record(&mut self, report: &FrameReport) {
        self.renderer_cpu_ms = report.cpu_ms;
        for (timing, fresh) in &mut self.passes {
            *fresh = report.pass_ms(&timing.pass).is_some();
        }
        for p in &report.passes {
            match self.passes.iter_mut().find(|(t, _)| t.pass == p.pass) {
                Some((t, _)) => t.ms = p.ms,
                None => self.passes.push((p.clone(), true)),
            }
        }
        let order = |name: &str| pass::ALL.iter().position(|&p| p == name).unwrap_or(pass::ALL.len());
        self.passes.sort_by_key(|(t, _)| order(&t.pass));
        let mut frame = [0.0; pass::ALL.len()];
        for p in &report.passes {
            if let Some(i) = pass::ALL.iter().position(|&name| name == p.pass) {
                frame[i] = p.ms as f32;
            }
        }
        if self.history.len() == HISTORY_FRAMES {
            self.history.pop_front();
        }
        self.history.push_back(frame);
    }

    pub fn presented(&mut self, cpu_ms: f64) {
        let now = Instant::now();
        self.frames.push_back((now, cpu_ms));
        while self.frames.len() > 2 && now - self.frames[0].0 > Duration::from_secs(1) {
            self.frames.pop_front();
        }
    }

    pub fn fps(&self) -> f64 {
        match (self.frames.front(), self.frames.back()) {
            (Some(a), Some(b)) if b.0 > a.0 => (self.frames.len() - 1) as f64 / (b.0 - a.0).as_secs_f64(),
            _ => 0.0,
        }
    }

    pub fn cpu_ms(&self) -> f64 {
        self.frames.iter().map(|f| f.1).sum::<f64>() / self.frames.len().max(1) as f64
    }
}

/// The present mode as the panel names it.
pub fn present_mode_name(mode: vk::PresentModeKHR) -> String {
    match mode {
        vk::PresentModeKHR::FIFO => "FIFO".into(),
        vk::PresentModeKHR::MAILBOX => "mailbox".into(),
        vk::PresentModeKHR::IMMEDIATE => "immediate".into(),
        vk::PresentModeKHR::FIFO_RELAXED => "FIFO relaxed".into(),
        other => format!("{other:?}"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lightwave::renderer::Recomputed;

    fn report(passes: &[(&str, f64)]) -> FrameReport {
        let passes: Vec<PassTiming> =
            passes.iter().map(|(p, ms)| PassTiming { pass: p.to_string(), ms: *ms }).collect();
        FrameReport {
            frame: 0,
            gpu_frame_ms: 0.0,
            cpu_ms: 0.5,
            vpl_cpu_ms: 0.0,
            near_field_cpu_ms: 0.0,
            cut_fallback_tiles: 0,
            recomputed: Recomputed::default(),
            passes,
        }
    }

    #[test]
    fn passes_keep_the_renderers_order_and_say_which_ran_last() {
        let mut m = Measures::default();
        m.record(&report(&[(pass::FINAL, 2.0), (pass::GATHER, 9.0), (pass::DIRECT_SHADOW_MAP, 1.0)]));
        m.record(&report(&[(pass::FINAL, 3.0)]));
        let names: Vec<&str> = m.passes.iter().map(|(t, _)| t.pass.as_str()).collect();
        assert_eq!(names, [pass::DIRECT_SHADOW_MAP, pass::GATHER, pass::FINAL]);
        let fresh: Vec<bool> = m.passes.iter().map(|p| p.1).collect();
        assert_eq!(fresh, [false, false, true]);
        assert_eq!((m.passes[2].0.ms, m.renderer_cpu_ms), (3.0, 0.5));
        // The graph's history has one entry per frame, each pass in its place.
        assert_eq!(m.history.len(), 2);
        assert_eq!(m.history[0], [1.0, 0.0, 9.0, 2.0, 0.0]);
        assert_eq!(m.history[1], [0.0, 0.0, 0.0, 3.0, 0.0]);
    }

    #[test]
    fn the_history_keeps_the_last_frames_only() {
        let mut m = Measures::default();
        for i in 0..HISTORY_FRAMES + 7 {
            m.record(&report(&[(pass::GATHER, i as f64)]));
        }
        assert_eq!(m.history.len(), HISTORY_FRAMES);
        assert_eq!((m.history[0][2], m.history[HISTORY_FRAMES - 1][2]), (7.0, (HISTORY_FRAMES + 6) as f32));
    }

    #[test]
    fn frame_rate_and_cpu_time_average_the_recent_frames() {
        let mut m = Measures::default();
        assert_eq!(m.fps(), 0.0);
        for cpu in [1.0, 2.0, 3.0] {
            m.presented(cpu);
            std::thread::sleep(Duration::from_millis(10));
        }
        assert!((m.cpu_ms() - 2.0).abs() < 1e-9);
        assert!(m.fps() > 10.0 && m.fps() < 200.0, "{}", m.fps());
    }
}
