//! Positions back out of an extended XYZ trajectory that `xyz.rs` wrote:
//! each frame's time and its particles' `pos` columns, for the mesh caches
//! of a finished run.

/// Each frame's time (s), and each frame's positions (m).
pub type Frames = (Vec<f64>, Vec<Vec<[f32; 3]>>);

/// Times (s) and positions (m) of every frame of `text`, each frame of `n`
/// particles; the error names the line.
pub fn read_positions(text: &str, n: usize) -> Result<Frames, String> {
    let mut lines = text.lines().enumerate();
    let (mut times, mut frames) = (Vec::new(), Vec::new());
    while let Some((k, count)) = lines.next() {
        if count.trim().is_empty() {
            continue;
        }
        let line = k + 1;
        let count: usize = count
            .trim()
            .parse()
            .map_err(|_| format!("line {line}: {count:?} is not a particle count"))?;
        if count != n {
            return Err(format!(
                "line {line}: a frame of {count} particles, the run has {n}"
            ));
        }
        let (_, comment) = lines
            .next()
            .ok_or_else(|| format!("line {}: the frame ends before its comment", line + 1))?;
        let time = comment
            .split_whitespace()
            .find_map(|w| w.strip_prefix("Time="))
            .and_then(|t| t.parse::<f64>().ok())
            .ok_or_else(|| format!("line {}: no Time= in the frame's comment", line + 1))?;
        let mut frame = Vec::with_capacity(n);
        for _ in 0..n {
            let (k, l) = lines
                .next()
                .ok_or_else(|| format!("the frame of line {line} ends early"))?;
            let mut words = l.split_whitespace().skip(1);
            let mut p = [0.0f32; 3];
            for c in &mut p {
                *c = words
                    .next()
                    .and_then(|w| w.parse::<f64>().ok())
                    .ok_or_else(|| format!("line {}: no position", k + 1))?
                    as f32;
            }
            frame.push(p);
        }
        times.push(time);
        frames.push(frame);
    }
    Ok((times, frames))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_frames_come_back_with_their_times() {
        let text = "2\nProperties=pos Time=0 Step=0\nX 0 0 0 0 0 0 0 1\nX 1 0 0 0 0 0 0 0\n2\nProperties=pos Time=0.5 Step=5\nX 0 0 0 0 0 0 0 1\nX 1 -0.5 0.25 0 0 0 0 0\n";
        let (t, f) = read_positions(text, 2).expect("reads");
        assert_eq!(t, vec![0.0, 0.5]);
        assert_eq!(f[1][1], [1.0, -0.5, 0.25]);
        assert!(
            read_positions(text, 3)
                .expect_err("wrong count")
                .starts_with("line 1")
        );
    }
}
