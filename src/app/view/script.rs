//! `view --script FILE`: timed inputs, replayed by frame number.
//!
//! One command per line, `at <frame> <command> <arguments…>`; `#` starts a comment,
//! blank lines are skipped. A command runs just before frame `<frame>` (counted from 0)
//! is drawn; commands of the same frame run in file order. The commands:
//!
//! | command | arguments | effect |
//! |---|---|---|
//! | `light-move` | `dx dy dz` | moves the light by that much (metres) |
//! | `light-pos` | `x y z` | puts the light there |
//! | `light-dir` | `x y z` | aims the light along that direction |
//! | `camera-move` | `dx dy dz` | moves the camera (and its target) |
//! | `object-move` | `name dx dy dz` | moves the named object |
//! | `mode` | `direct`, `indirect-no-shadows`, `accurate`, `integrated` (or 1–4) | switches mode |
//! | `wave` | `surface` or `volume` | switches where the VPLs sit |
//! | `set` | `angle`, `k`, `n`, `steps` or `sm-ratio`, then a value | changes a parameter |
//! | `resize` | `width height` | resizes the window: that frame is drawn at the new size |
//! | `overlay` / `help` | `on` or `off` | shows or hides the stats panel / the help |
//! | `screenshot` | `path.png` | saves that frame (the swapchain image), even one that a `close` of the same frame ends on |
//! | `close` | | closes the window, as its close button does |
//! | `fail-allocation` | `k` | makes the k-th device allocation from now fail as on a full device (to see, and test, that a live change which runs out of memory keeps the current settings) |
//!
//! Any error names the file and line, and exits with status 2.
use crate::lightwave::settings::{Mode, Wave, MAX_INDIRECT_MAPS, MAX_STEPS};
use crate::lightwave::vpl::MAX_VPLS_PER_RAY;
use glam::Vec3;
use std::path::{Path, PathBuf};

/// A parameter the panel's sliders and radio buttons change.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Param {
    Angle,
    VplsPerRay,
    IndirectShadowMaps,
    Steps,
    SmRatio,
}

impl Param {
    fn parse(word: &str) -> Option<Param> {
        Some(match word {
            "angle" => Param::Angle,
            "k" | "vpls-per-ray" => Param::VplsPerRay,
            "n" | "indirect-shadow-maps" => Param::IndirectShadowMaps,
            "steps" => Param::Steps,
            "sm-ratio" => Param::SmRatio,
            _ => return None,
        })
    }

    /// The whole numbers `set` takes for this parameter (`None`: the shadow-map ratio,
    /// which is a fraction). Checked on the number as typed: one past `u32` would
    /// otherwise be saturated, and the error would quote a number nobody wrote.
    fn whole_range(self) -> Option<std::ops::RangeInclusive<u32>> {
        match self {
            Param::Angle => Some(1..=90),
            Param::VplsPerRay => Some(1..=MAX_VPLS_PER_RAY),
            Param::IndirectShadowMaps => Some(0..=MAX_INDIRECT_MAPS),
            Param::Steps => Some(0..=MAX_STEPS),
            Param::SmRatio => None,
        }
    }
}

/// One scripted input.
#[derive(Clone, Debug, PartialEq)]
pub enum Command {
    LightMove(Vec3),
    LightPos(Vec3),
    LightDir(Vec3),
    CameraMove(Vec3),
    ObjectMove(String, Vec3),
    Mode(Mode),
    Wave(Wave),
    Set(Param, f32),
    Resize(u32, u32),
    Overlay(bool),
    Help(bool),
    Screenshot(PathBuf),
    Close,
    FailAllocation(u64),
}

/// A command and the frame it runs before.
#[derive(Clone, Debug, PartialEq)]
pub struct Timed {
    pub frame: u64,
    pub command: Command,
    /// 1-based, for messages.
    pub line: usize,
}

/// A parsed script, in the order the commands run.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Script {
    commands: Vec<Timed>,
    next: usize,
}

const COMMANDS: &str =
    "light-move, light-pos, light-dir, camera-move, object-move, mode, wave, set, resize, overlay, help, screenshot, close, fail-allocation";

impl Script {
    /// Reads and parses `path`; errors are `path:line: what`.
    pub fn load(path: &Path) -> Result<Script, String> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| format!("cannot read --script {}: {e}", path.display()))?;
        Script::parse(&text).map_err(|(line, e)| format!("{}:{line}: {e}", path.display()))
    }

    /// Parses script text; an error carries its 1-based line number.
    pub fn parse(text: &str) -> Result<Script, (usize, String)> {
        let mut commands = Vec::new();
        for (i, raw) in text.lines().enumerate() {
            let line = raw.split('#').next().unwrap_or("").trim();
            if line.is_empty() {
                continue;
            }
            let (frame, command) = parse_line(line).map_err(|e| (i + 1, e))?;
            commands.push(Timed { frame, command, line: i + 1 });
        }
        // Stable: same-frame commands keep their file order.
        commands.sort_by_key(|c| c.frame);
        Ok(Script { commands, next: 0 })
    }

    /// The commands due before frame `frame` that have not run yet.
    pub fn due(&mut self, frame: u64) -> Vec<Timed> {
        let start = self.next;
        while self.next < self.commands.len() && self.commands[self.next].frame <= frame {
            self.next += 1;
        }
        self.commands[start..self.next].to_vec()
    }

    /// Every command, in the order they run.
    pub fn commands(&self) -> &[Timed] {
        &self.commands
    }

    /// The frame of the last command (to warn when `--frames` ends before it).
    pub fn last_frame(&self) -> Option<u64> {
        self.commands.last().map(|c| c.frame)
    }
}

fn parse_line(line: &str) -> Result<(u64, Command), String> {
    let words: Vec<&str> = line.split_whitespace().collect();
    if words[0] != "at" || words.len() < 3 {
        return Err(format!("expected `at <frame> <command> …`, got `{line}`"));
    }
    let frame =
        words[1].parse::<u64>().map_err(|_| format!("frame `{}` is not a whole number ≥ 0", words[1]))?;
    Ok((frame, parse_command(words[2], &words[3..])?))
}

fn parse_command(name: &str, args: &[&str]) -> Result<Command, String> {
    let command = match name {
        "light-move" => Command::LightMove(vec3(name, args)?),
        "light-pos" => Command::LightPos(vec3(name, args)?),
        "light-dir" => {
            let d = vec3(name, args)?;
            if d.length() < 1e-6 {
                return Err("light-dir needs a non-zero direction".into());
            }
            Command::LightDir(d.normalize())
        }
        "camera-move" => Command::CameraMove(vec3(name, args)?),
        "object-move" => match args.split_first() {
            Some((object, rest)) => Command::ObjectMove(object.to_string(), vec3(name, rest)?),
            None => return Err("object-move needs an object name and dx dy dz".into()),
        },
        "mode" => Command::Mode(mode(one(name, args)?)?),
        "wave" => Command::Wave(wave(one(name, args)?)?),
        "set" => set(args)?,
        "resize" => resize(args)?,
        "overlay" => Command::Overlay(on_off(name, args)?),
        "help" => Command::Help(on_off(name, args)?),
        "screenshot" => {
            let path = one(name, args)?;
            if !path.to_ascii_lowercase().ends_with(".png") {
                return Err(format!("screenshot path `{path}` must end in .png"));
            }
            Command::Screenshot(PathBuf::from(path))
        }
        "close" => {
            count(name, args, 0)?;
            Command::Close
        }
        "fail-allocation" => match one(name, args)?.parse::<u64>() {
            Ok(k) if k > 0 => Command::FailAllocation(k),
            _ => return Err(format!("fail-allocation: `{}` must be a whole number >= 1", args[0])),
        },
        other => return Err(format!("unknown command `{other}` (use one of: {COMMANDS})")),
    };
    Ok(command)
}

fn count(name: &str, args: &[&str], n: usize) -> Result<(), String> {
    if args.len() != n {
        return Err(format!("{name} takes {n} argument(s), got {}", args.len()));
    }
    Ok(())
}

fn one<'a>(name: &str, args: &[&'a str]) -> Result<&'a str, String> {
    count(name, args, 1)?;
    Ok(args[0])
}

fn number(name: &str, word: &str) -> Result<f32, String> {
    word.parse::<f32>()
        .ok()
        .filter(|v| v.is_finite())
        .ok_or_else(|| format!("{name}: `{word}` is not a number"))
}

fn vec3(name: &str, args: &[&str]) -> Result<Vec3, String> {
    count(name, args, 3)?;
    Ok(Vec3::new(number(name, args[0])?, number(name, args[1])?, number(name, args[2])?))
}

fn mode(word: &str) -> Result<Mode, String> {
    Ok(match word {
        "direct" | "1" => Mode::Direct,
        "indirect-no-shadows" | "2" => Mode::IndirectNoShadows,
        "accurate" | "3" => Mode::Accurate,
        "integrated" | "4" => Mode::Integrated,
        other => {
            return Err(format!(
                "unknown mode `{other}` (use direct, indirect-no-shadows, accurate, integrated, or 1-4)"
            ))
        }
    })
}

fn wave(word: &str) -> Result<Wave, String> {
    match word {
        "surface" => Ok(Wave::Surface),
        "volume" => Ok(Wave::Volume),
        other => Err(format!("unknown wave `{other}` (use surface or volume)")),
    }
}

fn set(args: &[&str]) -> Result<Command, String> {
    count("set", args, 2)?;
    let param = Param::parse(args[0])
        .ok_or_else(|| format!("set: unknown parameter `{}` (use angle, k, n, steps, sm-ratio)", args[0]))?;
    let value = number("set", args[1])?;
    let Some(range) = param.whole_range() else { return Ok(Command::Set(param, value)) };
    if value < 0.0 || value.fract() != 0.0 {
        return Err(format!("set {}: `{}` is not a whole number ≥ 0", args[0], args[1]));
    }
    if !(*range.start() as f32..=*range.end() as f32).contains(&value) {
        let (low, high) = (range.start(), range.end());
        return Err(format!("set {}: `{}` is out of range: use {low}..={high}", args[0], args[1]));
    }
    Ok(Command::Set(param, value))
}

fn resize(args: &[&str]) -> Result<Command, String> {
    count("resize", args, 2)?;
    let size = |w: &str| w.parse::<u32>().ok().filter(|v| (1..=8192).contains(v));
    match (size(args[0]), size(args[1])) {
        (Some(w), Some(h)) => Ok(Command::Resize(w, h)),
        _ => Err(format!("resize: `{} {}` must be two whole numbers in 1..=8192", args[0], args[1])),
    }
}

fn on_off(name: &str, args: &[&str]) -> Result<bool, String> {
    match one(name, args)? {
        "on" => Ok(true),
        "off" => Ok(false),
        other => Err(format!("{name}: `{other}` is not on or off")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn commands_parse_and_run_in_frame_order() {
        let text = "# a comment\n\
                    at 10 mode accurate\n\
                    \n\
                    at 2 light-move -0.5 0 0.25   # trailing comment\n\
                    at 10 resize 320 180\n\
                    at 15 wave volume\n\
                    at 12 set sm-ratio 0.5\n\
                    at 12 object-move tall-box 0 0.1 0\n\
                    at 20 screenshot out.png\n\
                    at 30 close\n";
        let mut s = Script::parse(text).unwrap();
        assert_eq!(s.last_frame(), Some(30));
        assert_eq!(s.due(1), vec![]);
        let due = s.due(2);
        assert_eq!(due.len(), 1);
        assert_eq!(due[0].command, Command::LightMove(Vec3::new(-0.5, 0.0, 0.25)));
        assert_eq!(due[0].line, 4);
        let ten: Vec<Command> = s.due(11).into_iter().map(|t| t.command).collect();
        assert_eq!(ten, [Command::Mode(Mode::Accurate), Command::Resize(320, 180)]);

        let twelve: Vec<Command> = s.due(12).into_iter().map(|t| t.command).collect();
        assert_eq!(
            twelve,
            [
                Command::Set(Param::SmRatio, 0.5),
                Command::ObjectMove("tall-box".into(), Vec3::new(0.0, 0.1, 0.0))
            ]
        );
        assert_eq!(s.due(15).iter().map(|t| &t.command).collect::<Vec<_>>(), [&Command::Wave(Wave::Volume)]);
        assert_eq!(s.due(100).len(), 2);
        assert!(s.due(200).is_empty());
    }

    #[test]
    fn bad_lines_say_which_line_and_why() {
        for (text, line, why) in [
            ("at 1 lihgt-move 0 0 0", 1, "unknown command `lihgt-move`"),
            ("\n\nat x mode direct", 3, "not a whole number"),
            ("mode direct", 1, "expected `at <frame>"),
            ("at 1 light-move 0 0", 1, "takes 3 argument(s)"),
            ("at 1 light-move 0 zero 0", 1, "`zero` is not a number"),
            ("at 1 mode sideways", 1, "unknown mode"),
            ("at 1 wave tidal", 1, "unknown wave `tidal` (use surface or volume)"),
            ("at 1 resize 0 100", 1, "1..=8192"),
            ("at 1 set colour 3", 1, "unknown parameter"),
            ("at 1 set k 2.5", 1, "whole number"),
            // Past u32: the number as typed, and the parameter's own limits (0..=64).
            ("at 1 set n 5000000000", 1, "set n: `5000000000` is out of range: use 0..=64"),
            ("at 1 set k 17", 1, "set k: `17` is out of range: use 1..=16"),
            ("at 1 set steps 65", 1, "use 0..=64"),
            ("at 1 set angle 0", 1, "use 1..=90"),
            ("at 1 screenshot out.jpg", 1, "must end in .png"),
            ("at 1 overlay maybe", 1, "not on or off"),
            ("at 1 light-dir 0 0 0", 1, "non-zero"),
        ] {
            let (l, e) = Script::parse(text).unwrap_err();
            assert_eq!(l, line, "{text}");
            assert!(e.contains(why), "{text}: {e}");
        }
    }
}
