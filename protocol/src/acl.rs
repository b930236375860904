//! Who may do what on the bus: the one table the router's access-control list is written from.
//!
//! Every identity of a secure deployment has a [`IdentityKind`]; [`grants`] says, in terms of
//! the key functions of [`Keys`], what that kind may publish, subscribe to, query, serve and
//! declare alive. [`access_control`] turns the table and a list of identities into Zenoh 1.x's
//! `access_control` configuration (default deny) for the router. Because the rules are built
//! from the same functions that build the keys, they cannot drift from `keys.rs`.
//!
//! Zenoh's ACL checks each message where it crosses the router: `ingress` from the sender's
//! link, `egress` to the receiver's. So a subscription needs `declare_subscriber` in and `put`
//! out; a query needs `query` in from the caller and out to the responder, and `reply` the
//! other way; a queryable or liveliness token needs its declaration allowed.

use serde::{Deserialize, Serialize};
use serde_json::{json, Value};

use crate::keys::Keys;
use crate::role::Role;

crate::named_enum! {
    /// The kinds of identity a secure deployment issues certificates for. A process kind has
    /// the name of the role it plays ([`IdentityKind::role`]).
    #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
    #[serde(rename_all = "kebab-case")]
    pub enum IdentityKind, UnknownIdentityKind "identity kind" {
        Operator => Role::Operator.as_str(),
        ActionReflector => Role::ActionReflector.as_str(),
        TrajectoryReflector => Role::TrajectoryReflector.as_str(),
        GlobalReflector => Role::GlobalReflector.as_str(),
        Progressor => Role::Progressor.as_str(),
        Explorer => Role::Explorer.as_str(),
        DeviceBridge => Role::DeviceBridge.as_str(),
        Recorder => Role::Recorder.as_str(),
        /// A person at the command line: `mobileuse run`, `act`, `explore`, `devices`,
        /// `screenshot`.
        Admin => "admin",
        /// Read-only: `mobileuse monitor` and dashboards.
        Monitor => "monitor",
        /// The web console (`mobileuse console`): starts, follows and cancels tasks through
        /// the operators and shows the phones' screens, but never acts on a phone itself.
        Console => "console",
    }
}

impl IdentityKind {
    /// The role this identity's processes speak as in their envelopes.
    pub fn role(self) -> Role {
        match self {
            IdentityKind::Operator => Role::Operator,
            IdentityKind::ActionReflector => Role::ActionReflector,
            IdentityKind::TrajectoryReflector => Role::TrajectoryReflector,
            IdentityKind::GlobalReflector => Role::GlobalReflector,
            IdentityKind::Progressor => Role::Progressor,
            IdentityKind::Explorer => Role::Explorer,
            IdentityKind::DeviceBridge => Role::DeviceBridge,
            IdentityKind::Recorder => Role::Recorder,
            IdentityKind::Admin | IdentityKind::Monitor | IdentityKind::Console => Role::Cli,
        }
    }
}

/// One kind of access to a key expression.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Access {
    /// Put samples.
    Publish,
    /// Declare a subscriber and receive samples.
    Subscribe,
    /// Send queries and receive their replies.
    Query,
    /// Declare a queryable, receive queries and reply.
    Serve,
    /// Declare a liveliness token.
    Alive,
    /// Watch and query liveliness tokens.
    WatchAlive,
}

impl Access {
    /// The Zenoh ACL `(message, flow)` pairs this access needs at the router.
    fn zenoh_messages(self) -> &'static [(&'static str, &'static str)] {
        match self {
            Access::Publish => &[("put", "ingress")],
            Access::Subscribe => &[("declare_subscriber", "ingress"), ("put", "egress")],
            Access::Query => &[("query", "ingress"), ("reply", "egress")],
            Access::Serve => &[
                ("declare_queryable", "ingress"),
                ("query", "egress"),
                ("reply", "ingress"),
            ],
            Access::Alive => &[("liveliness_token", "ingress")],
            Access::WatchAlive => &[
                ("declare_liveliness_subscriber", "ingress"),
                ("liveliness_query", "ingress"),
                ("liveliness_token", "egress"),
                ("reply", "egress"),
            ],
        }
    }

    fn as_str(self) -> &'static str {
        match self {
            Access::Publish => "publish",
            Access::Subscribe => "subscribe",
            Access::Query => "query",
            Access::Serve => "serve",
            Access::Alive => "alive",
            Access::WatchAlive => "watch-alive",
        }
    }
}

/// One line of the table: an access to a key expression.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Grant {
    pub access: Access,
    pub key: String,
}

fn grant(access: Access, key: String) -> Grant {
    Grant { access, key }
}

/// What an identity of `kind` may do on the bus of `keys`. Everything else is denied.
pub fn grants(kind: IdentityKind, keys: &Keys) -> Vec<Grant> {
    use Access::*;
    let role = kind.role();
    // Every process may see who is alive and declare its own role's token.
    let mut out = vec![
        grant(WatchAlive, keys.alive_all()),
        grant(Alive, keys.alive_role(role)),
    ];
    let drive_phone = || {
        vec![
            grant(Query, keys.all_act()),
            grant(Query, keys.all_lease()),
            grant(Query, keys.all_capture()),
            grant(Query, keys.all_frames()),
            grant(Query, keys.all_device_info()),
        ]
    };
    let serve_own = || grant(Serve, keys.all_services(role));
    match kind {
        IdentityKind::Operator => {
            out.push(grant(Publish, keys.all_tasks()));
            out.push(serve_own());
            out.extend(drive_phone());
            for service in [
                Role::ActionReflector,
                Role::TrajectoryReflector,
                Role::GlobalReflector,
                Role::Progressor,
            ] {
                out.push(grant(Query, keys.all_services(service)));
            }
            out.push(grant(Query, keys.knowledge_query()));
        }
        IdentityKind::ActionReflector
        | IdentityKind::TrajectoryReflector
        | IdentityKind::GlobalReflector
        | IdentityKind::Progressor => {
            out.push(serve_own());
            out.push(grant(Query, keys.all_frames()));
        }
        IdentityKind::Explorer => {
            // Exploration drives the phone itself, behind its own safety check.
            out.push(serve_own());
            out.push(grant(Serve, keys.knowledge_query()));
            out.push(grant(Alive, keys.alive_role(Role::Knowledge)));
            out.extend(drive_phone());
        }
        IdentityKind::DeviceBridge => {
            out.push(grant(Serve, keys.all_devices()));
            out.push(grant(Publish, keys.all_device_info()));
            out.push(grant(Alive, keys.all_device_alive()));
        }
        IdentityKind::Recorder => {
            // Hears every task's records, fetches their frames and fills its gaps from the
            // operators' logs; it drives nothing and publishes nothing.
            out.push(grant(Subscribe, keys.all_tasks()));
            out.push(grant(Query, keys.all_frames()));
            out.push(grant(Query, keys.all_operator_logs()));
        }
        IdentityKind::Admin => {
            out.push(grant(Subscribe, keys.everything()));
            out.extend(drive_phone());
            out.push(grant(Query, keys.all_services(Role::Operator)));
            out.push(grant(Query, keys.all_services(Role::Explorer)));
            out.push(grant(Query, keys.knowledge_query()));
        }
        IdentityKind::Monitor => {
            out.push(grant(Subscribe, keys.everything()));
        }
        IdentityKind::Console => {
            // Follows tasks, shows screens and frames, asks the operators to start, report
            // on and cancel tasks and the knowledge service to search; no `act`, no lease.
            out.push(grant(Subscribe, keys.all_tasks()));
            out.push(grant(Query, keys.all_capture()));
            out.push(grant(Query, keys.all_frames()));
            out.push(grant(Query, keys.all_device_info()));
            out.push(grant(Query, keys.all_services(Role::Operator)));
            out.push(grant(Query, keys.knowledge_query()));
        }
    }
    out
}

/// One identity of a deployment: its name (certificate common name and user name) and kind.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct IdentityEntry {
    pub name: String,
    pub kind: IdentityKind,
}

/// Zenoh's `access_control` configuration for the router: default deny, and for every kind
/// present in `identities` one subject (its identities' common names, each with the same user
/// name) and one rule per grant.
pub fn access_control(keys: &Keys, identities: &[IdentityEntry]) -> Value {
    let mut rules = Vec::new();
    let mut subjects = Vec::new();
    let mut policies = Vec::new();
    for kind in IdentityKind::ALL {
        let names: Vec<&str> = identities
            .iter()
            .filter(|i| i.kind == kind)
            .map(|i| i.name.as_str())
            .collect();
        if names.is_empty() {
            continue;
        }
        // One subject per identity: within a subject Zenoh matches every combination of
        // its lists, so a common name must go with its own user name only.
        let subject_ids: Vec<String> = names
            .iter()
            .map(|name| {
                let id = format!("id-{name}");
                subjects.push(json!({
                    "id": id,
                    "cert_common_names": [name],
                    "usernames": [name],
                }));
                id
            })
            .collect();
        let mut rule_ids = Vec::new();
        for (n, grant) in grants(kind, keys).into_iter().enumerate() {
            for (m, (message, flow)) in grant.access.zenoh_messages().iter().enumerate() {
                let id = format!("{kind}-{n}-{}-{m}", grant.access.as_str());
                rules.push(json!({
                    "id": id,
                    "messages": [message],
                    "flows": [flow],
                    "permission": "allow",
                    "key_exprs": [grant.key],
                }));
                rule_ids.push(id);
            }
        }
        policies.push(json!({
            "id": format!("policy-{kind}"),
            "rules": rule_ids,
            "subjects": subject_ids,
        }));
    }
    json!({
        "enabled": true,
        "default_permission": "deny",
        "rules": rules,
        "subjects": subjects,
        "policies": policies,
    })
}

/// The table as Markdown rows (`| identity | access | key |`), for ARCHITECTURE.md and
/// `mobileuse secure acl`.
pub fn table(keys: &Keys) -> String {
    let mut out = String::from("| identity | may | key expression |\n|---|---|---|\n");
    for kind in IdentityKind::ALL {
        for g in grants(kind, keys) {
            out.push_str(&format!(
                "| {kind} | {} | `{}` |\n",
                g.access.as_str(),
                g.key
            ));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn can(kind: IdentityKind, access: Access, key: &str) -> bool {
        grants(kind, &Keys::default())
            .iter()
            .any(|g| g.access == access && key_covers(&g.key, key))
    }

    /// Whether pattern `pattern` (with `*` and a trailing `**`) covers concrete `key`.
    fn key_covers(pattern: &str, key: &str) -> bool {
        let p: Vec<&str> = pattern.split('/').collect();
        let k: Vec<&str> = key.split('/').collect();
        for (i, chunk) in p.iter().enumerate() {
            if *chunk == "**" {
                return k.len() >= i;
            }
            match k.get(i) {
                Some(c) if *chunk == "*" || chunk == c => {}
                _ => return false,
            }
        }
        p.len() == k.len()
    }

    #[test]
    fn only_the_operator_admin_and_explorer_drive_a_phone() {
        let act = "mobileuse/device/127.0.0.1:6520/act";
        for kind in IdentityKind::ALL {
            let expected = matches!(
                kind,
                IdentityKind::Operator | IdentityKind::Admin | IdentityKind::Explorer
            );
            assert_eq!(can(kind, Access::Query, act), expected, "{kind}");
        }
    }

    #[test]
    fn a_process_kind_has_its_roles_name() {
        for kind in IdentityKind::ALL {
            if kind.role() != Role::Cli {
                assert_eq!(kind.as_str(), kind.role().as_str());
            }
            assert_eq!(kind.as_str().parse::<IdentityKind>().unwrap(), kind);
            let json = serde_json::to_string(&kind).unwrap();
            assert_eq!(json, format!("\"{}\"", kind.as_str()));
        }
    }

    #[test]
    fn only_the_operator_writes_tasks_and_only_bridges_serve_devices() {
        for kind in IdentityKind::ALL {
            assert_eq!(
                can(kind, Access::Publish, "mobileuse/task/t1/event"),
                kind == IdentityKind::Operator,
                "{kind}"
            );
            assert_eq!(
                can(kind, Access::Serve, "mobileuse/device/x/act"),
                kind == IdentityKind::DeviceBridge,
                "{kind}"
            );
            assert_eq!(
                can(kind, Access::Publish, "mobileuse/device/x/info"),
                kind == IdentityKind::DeviceBridge,
                "{kind}"
            );
        }
    }

    #[test]
    fn monitor_reads_everything_and_writes_nothing() {
        let g = grants(IdentityKind::Monitor, &Keys::default());
        assert!(can(
            IdentityKind::Monitor,
            Access::Subscribe,
            "mobileuse/task/t/step/1"
        ));
        assert!(g.iter().all(|g| matches!(
            g.access,
            Access::Subscribe | Access::WatchAlive | Access::Alive
        )));
    }

    /// `mobileuse follow` and `mobileuse cancel` (and the console's buttons for a task it did
    /// not start) ask every operator at once.
    #[test]
    fn people_and_the_console_may_ask_every_operator_but_monitors_may_not() {
        let keys = Keys::default();
        for key in [keys.all_operator_statuses(), keys.all_operator_cancels()] {
            assert!(can(IdentityKind::Admin, Access::Query, &key), "{key}");
            assert!(can(IdentityKind::Console, Access::Query, &key), "{key}");
            assert!(!can(IdentityKind::Monitor, Access::Query, &key), "{key}");
            assert!(
                !can(IdentityKind::DeviceBridge, Access::Query, &key),
                "{key}"
            );
        }
    }

    #[test]
    fn the_console_starts_tasks_but_never_acts() {
        let console = IdentityKind::Console;
        for key in [
            "mobileuse/svc/operator/op-1",
            "mobileuse/svc/operator/op-1/status",
            "mobileuse/svc/operator/op-1/cancel",
            "mobileuse/device/x/capture",
            "mobileuse/device/x/frame/f1",
            "mobileuse/device/x/info",
            "mobileuse/knowledge/query",
        ] {
            assert!(can(console, Access::Query, key), "{key}");
        }
        assert!(can(console, Access::Subscribe, "mobileuse/task/t/step/1"));
        for key in [
            "mobileuse/device/x/act",
            "mobileuse/device/x/lease",
            "mobileuse/svc/explorer/e",
        ] {
            assert!(!can(console, Access::Query, key), "{key}");
        }
        assert!(!can(console, Access::Subscribe, "mobileuse/device/x/info"));
    }

    #[test]
    fn services_serve_only_their_own_role() {
        for kind in IdentityKind::ALL {
            for role in Role::ALL {
                let key = format!("mobileuse/svc/{role}/x");
                // A bridge serves `device/**`, not a `svc/` key of its own.
                let own = kind.role() == role
                    && !matches!(
                        kind,
                        IdentityKind::Admin
                            | IdentityKind::Monitor
                            | IdentityKind::Console
                            | IdentityKind::DeviceBridge
                            | IdentityKind::Recorder
                    );
                assert_eq!(can(kind, Access::Serve, &key), own, "{kind} serving {role}");
            }
            for role in Role::ALL {
                let key = format!("mobileuse/alive/{role}/x");
                let own = kind.role() == role
                    || (kind == IdentityKind::Explorer && role == Role::Knowledge);
                assert_eq!(
                    can(kind, Access::Alive, &key),
                    own,
                    "{kind} alive as {role}"
                );
            }
        }
    }

    #[test]
    fn access_control_is_default_deny_with_one_subject_per_identity() {
        let ids = vec![
            IdentityEntry {
                name: "operator".into(),
                kind: IdentityKind::Operator,
            },
            IdentityEntry {
                name: "bridge-pi".into(),
                kind: IdentityKind::DeviceBridge,
            },
            IdentityEntry {
                name: "bridge-lab".into(),
                kind: IdentityKind::DeviceBridge,
            },
        ];
        let acl = access_control(&Keys::new("lab").unwrap(), &ids);
        assert_eq!(acl["default_permission"], "deny");
        assert_eq!(acl["subjects"].as_array().unwrap().len(), 3);
        assert_eq!(acl["policies"].as_array().unwrap().len(), 2);
        let rules = acl["rules"].as_array().unwrap();
        assert!(rules
            .iter()
            .all(|r| r["key_exprs"][0].as_str().unwrap().starts_with("lab/")));
        let bridge = acl["policies"]
            .as_array()
            .unwrap()
            .iter()
            .find(|p| p["id"] == "policy-device-bridge")
            .unwrap();
        assert_eq!(bridge["subjects"].as_array().unwrap().len(), 2);
    }
}
