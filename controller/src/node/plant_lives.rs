//! Every plant the controller served gets its `peer_gone`, even one that no
//! node listing ever showed.
//!
//! Liveness ([`shared::contract::liveness`]) lists the nodes every 200 ms.
//! A plant that starts, runs and is killed inside one listing gap (a
//! lockstep plant reaches sample 10 in a few ms) is never seen alive, and
//! its dead node can be removed by another process of the run — the
//! recorder's or the launcher's listing, or the restarted plant's own node
//! creation, which cleans up dead nodes — before this controller lists
//! again. No listing then shows that plant, alive or dead, and nothing would
//! say it ended. The controller knows it anyway: its handshake report named
//! its pid, and the restart (a new plant's samples counting from 0 again)
//! proves it is gone. [`PlantLives`] keeps the plants known from reports
//! and listings, and when a restart is confirmed names the ones that ended
//! unreported, so the controller publishes their `peer_gone` then.

/// The plants the controller knows of and whether their end was reported.
#[derive(Debug, Clone, Default)]
pub struct PlantLives {
    /// Pids of plants known (handshake report or node listing) whose end
    /// has not been reported.
    open: Vec<u32>,
    /// A plant's end was reported since the last restart (or the start).
    gone_reported: bool,
}

/// A plant whose end must be reported now.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct EndedPlant {
    /// Its pid, if a report or a listing named it.
    pub pid: Option<u32>,
}

impl EndedPlant {
    /// The `peer_gone` text.
    pub fn describe(&self) -> String {
        let who = match self.pid {
            Some(pid) => format!("pid {pid}"),
            None => "pid unknown".to_string(),
        };
        format!(
            "peer plant ({who}) gone: a restarted plant replaced it before a node listing showed it dead or leaving"
        )
    }
}

impl PlantLives {
    /// A plant with process id `pid` exists (its handshake report, or a
    /// listing that showed it appear).
    pub fn seen(&mut self, pid: u32) {
        if !self.open.contains(&pid) {
            self.open.push(pid);
        }
    }

    /// A listing reported the plant `pid` gone (died or left).
    pub fn gone(&mut self, pid: u32) {
        self.open.retain(|&known| known != pid);
        self.gone_reported = true;
    }

    /// A restarted plant was confirmed; `alive` are the plant pids the
    /// listing that confirmed it shows alive. Returns the plants whose end
    /// was not reported: every known plant not alive, or, if none is known
    /// besides at most one alive (the new plant) and no end was reported
    /// since the last restart, one of unknown pid (the plant that was
    /// replaced sent no report). With two known plants alive the replaced
    /// one may still live: nothing is reported.
    pub fn restarted(&mut self, alive: impl IntoIterator<Item = u32>) -> Vec<EndedPlant> {
        let alive: Vec<u32> = alive.into_iter().collect();
        let known_alive = self.open.iter().filter(|pid| alive.contains(pid)).count();
        let mut ended = Vec::new();
        self.open.retain(|pid| {
            let is_alive = alive.contains(pid);
            if !is_alive {
                ended.push(EndedPlant { pid: Some(*pid) });
            }
            is_alive
        });
        if ended.is_empty() && !self.gone_reported && known_alive <= 1 {
            ended.push(EndedPlant { pid: None });
        }
        for pid in alive {
            self.seen(pid);
        }
        self.gone_reported = false;
        ended
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_replaced_plant_that_no_listing_showed_is_reported_gone() {
        let mut lives = PlantLives::default();
        lives.seen(100); // the first plant's report
        lives.seen(200); // the restarted plant's report
        let ended = lives.restarted([200]);
        assert_eq!(ended, vec![EndedPlant { pid: Some(100) }]);
        assert!(ended[0].describe().contains("pid 100"));
        // The second restart replaces 200, which a listing saw die.
        lives.gone(200);
        lives.seen(300);
        assert!(lives.restarted([300]).is_empty());
    }

    #[test]
    fn an_end_already_reported_is_not_reported_again() {
        let mut lives = PlantLives::default();
        lives.seen(100);
        lives.gone(100);
        lives.seen(200);
        assert!(lives.restarted([200]).is_empty());
    }

    #[test]
    fn a_replaced_plant_still_alive_is_not_reported_gone() {
        let mut lives = PlantLives::default();
        lives.seen(100);
        lives.seen(200);
        assert!(lives.restarted([100, 200]).is_empty());
    }

    #[test]
    fn a_replaced_plant_without_a_report_is_still_reported() {
        let mut lives = PlantLives::default();
        let ended = lives.restarted([7]);
        assert_eq!(ended, vec![EndedPlant { pid: None }]);
        assert!(ended[0].describe().contains("pid unknown"));
        // The next restart replaces 7, known from the listing.
        assert_eq!(lives.restarted([8]), vec![EndedPlant { pid: Some(7) }]);
    }
}
