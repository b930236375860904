//! The roles a process can play on the bus. A role name is also a key chunk
//! (`mobileuse/alive/{role}/{instance}`, `mobileuse/svc/{role}/{instance}`).

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Role {
    Operator,
    ActionReflector,
    TrajectoryReflector,
    GlobalReflector,
    Progressor,
    Explorer,
    /// The knowledge store's retrieval service (run by the explorer process).
    Knowledge,
    DeviceBridge,
    /// The `mobileuse` command line (run, act, monitor, up).
    Cli,
    /// Test services and tools that are not part of the agent.
    Test,
}

impl Role {
    pub const ALL: [Role; 10] = [
        Role::Operator,
        Role::ActionReflector,
        Role::TrajectoryReflector,
        Role::GlobalReflector,
        Role::Progressor,
        Role::Explorer,
        Role::Knowledge,
        Role::DeviceBridge,
        Role::Cli,
        Role::Test,
    ];

    /// The role's name as it stands in keys and on the command line.
    pub fn as_str(self) -> &'static str {
        match self {
            Role::Operator => "operator",
            Role::ActionReflector => "action-reflector",
            Role::TrajectoryReflector => "trajectory-reflector",
            Role::GlobalReflector => "global-reflector",
            Role::Progressor => "progressor",
            Role::Explorer => "explorer",
            Role::Knowledge => "knowledge",
            Role::DeviceBridge => "device-bridge",
            Role::Cli => "cli",
            Role::Test => "test",
        }
    }
}

impl fmt::Display for Role {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown role {0:?}; known roles: operator, action-reflector, trajectory-reflector, global-reflector, progressor, explorer, knowledge, device-bridge, cli, test")]
pub struct UnknownRole(pub String);

impl FromStr for Role {
    type Err = UnknownRole;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Role::ALL
            .into_iter()
            .find(|r| r.as_str() == s)
            .ok_or_else(|| UnknownRole(s.to_owned()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_match_serde() {
        for role in Role::ALL {
            assert_eq!(role.as_str().parse::<Role>().unwrap(), role);
            let json = serde_json::to_string(&role).unwrap();
            assert_eq!(json, format!("\"{}\"", role.as_str()));
        }
    }
}
