//! Every key expression of the system, one function each. No other crate formats a key.
//!
//! All keys sit under one root (default `mobileuse`) so several installations can share a
//! router. Ids are inserted through their `key_chunk`, which never holds key syntax.

use crate::ids::{DeviceSerial, FrameId, InstanceId, TaskId};
use crate::messages::ReflectionLevel;
use crate::role::Role;

pub const DEFAULT_ROOT: &str = "mobileuse";

#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("bus root {0:?} must be one or more key chunks of ASCII letters, digits and `-_.`, separated by `/`")]
pub struct BadRoot(pub String);

/// Builds the keys of one installation.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Keys {
    root: String,
}

impl Default for Keys {
    fn default() -> Self {
        Self {
            root: DEFAULT_ROOT.to_owned(),
        }
    }
}

impl Keys {
    pub fn new(root: &str) -> Result<Self, BadRoot> {
        let ok = !root.is_empty()
            && root.split('/').all(|chunk| {
                !chunk.is_empty()
                    && chunk
                        .chars()
                        .all(|c| c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.'))
            });
        if ok {
            Ok(Self {
                root: root.to_owned(),
            })
        } else {
            Err(BadRoot(root.to_owned()))
        }
    }

    pub fn root(&self) -> &str {
        &self.root
    }

    /// `{root}/**`: everything, for monitors.
    pub fn everything(&self) -> String {
        format!("{}/**", self.root)
    }

    /// `{root}/task/{task_id}/event` — [`crate::TaskEvent`], published by the operator.
    pub fn task_event(&self, task: &TaskId) -> String {
        format!("{}/task/{}/event", self.root, task.key_chunk())
    }

    /// `{root}/task/*/event` — every task's lifecycle, for `mobileuse run` and monitors.
    pub fn all_task_events(&self) -> String {
        format!("{}/task/*/event", self.root)
    }

    /// `{root}/task/{task_id}/step/{n}` — [`crate::StepRecord`], published by the operator.
    pub fn step(&self, task: &TaskId, step: u32) -> String {
        format!("{}/task/{}/step/{step}", self.root, task.key_chunk())
    }

    /// `{root}/task/{task_id}/step/*` — every step record of one task.
    pub fn task_steps(&self, task: &TaskId) -> String {
        format!("{}/task/{}/step/*", self.root, task.key_chunk())
    }

    /// `{root}/task/{task_id}/step/*/reflection/*` — every reflection record of one task.
    pub fn task_reflections(&self, task: &TaskId) -> String {
        format!(
            "{}/task/{}/step/*/reflection/*",
            self.root,
            task.key_chunk()
        )
    }

    /// `{root}/task/{task_id}/step/*/progress` — every progress record of one task.
    pub fn task_progress(&self, task: &TaskId) -> String {
        format!("{}/task/{}/step/*/progress", self.root, task.key_chunk())
    }

    /// `{root}/task/{task_id}/**` — everything about one task.
    pub fn task_all(&self, task: &TaskId) -> String {
        format!("{}/task/{}/**", self.root, task.key_chunk())
    }

    /// `{root}/task/{task_id}/step/{n}/reflection/{level}` — [`crate::ReflectionRecord`],
    /// published by the operator with the reflector's result or why it was skipped.
    pub fn reflection(&self, task: &TaskId, step: u32, level: ReflectionLevel) -> String {
        format!(
            "{}/task/{}/step/{step}/reflection/{}",
            self.root,
            task.key_chunk(),
            level.as_str()
        )
    }

    /// `{root}/task/{task_id}/step/{n}/progress` — [`crate::ProgressRecord`], published by the
    /// operator with the progressor's summary or why it was skipped.
    pub fn progress(&self, task: &TaskId, step: u32) -> String {
        format!(
            "{}/task/{}/step/{step}/progress",
            self.root,
            task.key_chunk()
        )
    }

    /// `{root}/task/{task_id}/step/{n}/outcome` — [`crate::StepOutcomeRecord`], published by the
    /// operator once the step's action ran: its frames and timings.
    pub fn step_outcome(&self, task: &TaskId, step: u32) -> String {
        format!(
            "{}/task/{}/step/{step}/outcome",
            self.root,
            task.key_chunk()
        )
    }

    /// `{root}/task/{task_id}/call/{seq}` — [`crate::ModelCallRecord`], published by the
    /// operator for every model call of the task (its own, the reflectors', the progressor's).
    pub fn model_call(&self, task: &TaskId, seq: u32) -> String {
        format!("{}/task/{}/call/{seq}", self.root, task.key_chunk())
    }

    /// `{root}/task/{task_id}/step/*/outcome` — every [`crate::StepOutcomeRecord`] of one
    /// task.
    pub fn task_outcomes(&self, task: &TaskId) -> String {
        format!("{}/task/{}/step/*/outcome", self.root, task.key_chunk())
    }

    /// `{root}/task/{task_id}/call/*` — every [`crate::ModelCallRecord`] of one task.
    pub fn task_calls(&self, task: &TaskId) -> String {
        format!("{}/task/{}/call/*", self.root, task.key_chunk())
    }

    /// `{root}/svc/operator/{instance}/log` — queryable by that operator instance: a
    /// [`crate::TaskLogRequest`] gets a [`crate::TaskLogReply`], everything it published about
    /// its running and last finished tasks. A recorder that was away asks it to fill its gaps.
    pub fn operator_log(&self, instance: &InstanceId) -> String {
        format!(
            "{}/svc/{}/{}/log",
            self.root,
            Role::Operator.as_str(),
            instance.key_chunk()
        )
    }

    /// `{root}/svc/operator/*/log` — every operator instance's task log.
    pub fn all_operator_logs(&self) -> String {
        format!("{}/svc/{}/*/log", self.root, Role::Operator.as_str())
    }

    /// The keys a recorder subscribes to, one per published record kind of every task:
    /// events, steps, step outcomes, reflections, progress and model calls.
    pub fn recorded(&self) -> RecordedKeys {
        let task = format!("{}/task/*", self.root);
        RecordedKeys {
            events: format!("{task}/event"),
            steps: format!("{task}/step/*"),
            outcomes: format!("{task}/step/*/outcome"),
            reflections: format!("{task}/step/*/reflection/*"),
            progress: format!("{task}/step/*/progress"),
            calls: format!("{task}/call/*"),
        }
    }

    /// `{root}/device/{serial}/info` — [`crate::DeviceInfo`], published and answered by the
    /// bridge serving that device.
    pub fn device_info(&self, device: &DeviceSerial) -> String {
        format!("{}/device/{}/info", self.root, device.key_chunk())
    }

    /// `{root}/device/*/info` — all devices, for `mobileuse devices`.
    pub fn all_device_info(&self) -> String {
        format!("{}/device/*/info", self.root)
    }

    /// `{root}/device/{serial}/frame/{frame_id}` — queryable by the bridge: a
    /// [`crate::FrameRequest`] gets the [`crate::Frame`] in the asked format.
    pub fn frame(&self, device: &DeviceSerial, frame: &FrameId) -> String {
        format!(
            "{}/device/{}/frame/{}",
            self.root,
            device.key_chunk(),
            frame.key_chunk()
        )
    }

    /// `{root}/device/{serial}/frame/*` — the bridge's queryable for all frames of a device.
    pub fn frames(&self, device: &DeviceSerial) -> String {
        format!("{}/device/{}/frame/*", self.root, device.key_chunk())
    }

    /// `{root}/device/{serial}/capture` — queryable by the bridge: a
    /// [`crate::CaptureRequest`] gets the [`crate::FrameMeta`] of a fresh screenshot.
    pub fn capture(&self, device: &DeviceSerial) -> String {
        format!("{}/device/{}/capture", self.root, device.key_chunk())
    }

    /// `{root}/device/{serial}/act` — queryable by the bridge: an [`crate::ActionRequest`]
    /// gets an [`crate::ActionOutcome`]. The most sensitive key of the system: whoever may
    /// query it can tap anywhere on the phone. On the secure profile the router's ACL
    /// ([`crate::acl`]) lets only the operator, admin and explorer identities query it.
    pub fn act(&self, device: &DeviceSerial) -> String {
        format!("{}/device/{}/act", self.root, device.key_chunk())
    }

    /// `{root}/svc/{role}/{instance}` — queryable for one instance's work, declared by that
    /// service; the request and reply types depend on the role.
    pub fn service(&self, role: Role, instance: &InstanceId) -> String {
        format!(
            "{}/svc/{}/{}",
            self.root,
            role.as_str(),
            instance.key_chunk()
        )
    }

    /// `{root}/svc/operator/{instance}/status` — queryable by that operator instance: a
    /// [`crate::TaskStatusRequest`] gets a [`crate::TaskStatusReply`] (running at step n,
    /// finished with its result, or unknown). `mobileuse run` asks the operator that accepted
    /// its task here, and takes the result only from this reply, never from an event alone.
    pub fn operator_status(&self, instance: &InstanceId) -> String {
        format!(
            "{}/svc/{}/{}/status",
            self.root,
            Role::Operator.as_str(),
            instance.key_chunk()
        )
    }

    /// `{root}/svc/operator/{instance}/cancel` — queryable by that operator instance: a
    /// [`crate::TaskCancelRequest`] gets a [`crate::TaskCancelReply`] (whether the task was
    /// running there and now stops). The web console's cancel button asks the operator that
    /// accepted the task here.
    pub fn operator_cancel(&self, instance: &InstanceId) -> String {
        format!(
            "{}/svc/{}/{}/cancel",
            self.root,
            Role::Operator.as_str(),
            instance.key_chunk()
        )
    }

    /// `{root}/svc/operator/*/status` — every operator instance's status queryable (`mobileuse
    /// follow`, finding which operator runs a task another client submitted).
    pub fn all_operator_statuses(&self) -> String {
        format!("{}/svc/{}/*/status", self.root, Role::Operator.as_str())
    }

    /// `{root}/svc/operator/*/cancel` — every operator instance's cancel queryable (`mobileuse
    /// cancel`, which does not know which operator runs the task).
    pub fn all_operator_cancels(&self) -> String {
        format!("{}/svc/{}/*/cancel", self.root, Role::Operator.as_str())
    }

    /// The one role that writes what is read on `key` (a concrete key or a pattern), or `None`
    /// when several roles do or the key is not ours:
    ///
    /// | key | writer |
    /// |---|---|
    /// | `task/**` (events, steps, reflection and progress records) | operator |
    /// | `device/**` (info, and the replies of `act`, `capture`, `frame/*`) | device-bridge |
    /// | `svc/{role}/**` (the replies of that service) | `{role}` |
    /// | `knowledge/**` (the replies of `knowledge/query`) | knowledge |
    ///
    /// [`crate::Bus`] drops, with a warning, a message or reply on such a key whose envelope
    /// claims another role. A claim is only as good as the bus: on the secure profile the
    /// router's access-control list makes it true; on an open bus it keeps out the honest
    /// mistake and the careless forger, not one who claims the right role.
    pub fn writer(&self, key: &str) -> Option<Role> {
        let rest = key.strip_prefix(&self.root)?.strip_prefix('/')?;
        let mut chunks = rest.split('/');
        match chunks.next()? {
            "task" => Some(Role::Operator),
            "device" => Some(Role::DeviceBridge),
            "svc" => chunks.next()?.parse().ok(),
            "knowledge" => Some(Role::Knowledge),
            _ => None,
        }
    }

    /// `{root}/alive/{role}/{instance}` — liveliness token of every process.
    pub fn alive(&self, role: Role, instance: &InstanceId) -> String {
        format!(
            "{}/alive/{}/{}",
            self.root,
            role.as_str(),
            instance.key_chunk()
        )
    }

    /// `{root}/alive/{role}/*` — the live instances of one role.
    pub fn alive_role(&self, role: Role) -> String {
        format!("{}/alive/{}/*", self.root, role.as_str())
    }

    /// `{root}/alive/**` — every live process.
    pub fn alive_all(&self) -> String {
        format!("{}/alive/**", self.root)
    }

    /// `{root}/alive/device/{serial}` — liveliness token for a device while a bridge
    /// serves it and it is online.
    pub fn device_alive(&self, device: &DeviceSerial) -> String {
        format!("{}/alive/device/{}", self.root, device.key_chunk())
    }

    /// `{root}/knowledge/query` — queryable by the knowledge service: a
    /// [`crate::KnowledgeQuery`] gets a [`crate::KnowledgeReply`].
    pub fn knowledge_query(&self) -> String {
        format!("{}/knowledge/query", self.root)
    }

    /// `{root}/task/**` — everything about every task (written by the operator only).
    pub fn all_tasks(&self) -> String {
        format!("{}/task/**", self.root)
    }

    /// `{root}/device/**` — every device key (served and published by bridges only).
    pub fn all_devices(&self) -> String {
        format!("{}/device/**", self.root)
    }

    /// `{root}/device/{serial}/lease` — queryable, declared by the bridge: a
    /// [`crate::LeaseRequest`] takes (or gives back) the phone for one task, answered with a
    /// [`crate::LeaseReply`].
    pub fn lease(&self, device: &DeviceSerial) -> String {
        format!("{}/device/{}/lease", self.root, device.key_chunk())
    }

    /// `{root}/device/*/lease` — every device's lease queryable.
    pub fn all_lease(&self) -> String {
        format!("{}/device/*/lease", self.root)
    }

    /// `{root}/device/*/act` — every device's act queryable.
    pub fn all_act(&self) -> String {
        format!("{}/device/*/act", self.root)
    }

    /// `{root}/device/*/capture` — every device's capture queryable.
    pub fn all_capture(&self) -> String {
        format!("{}/device/*/capture", self.root)
    }

    /// `{root}/device/*/frame/*` — every frame of every device.
    pub fn all_frames(&self) -> String {
        format!("{}/device/*/frame/*", self.root)
    }

    /// `{root}/svc/{role}/**` — every instance's service keys of one role.
    pub fn all_services(&self, role: Role) -> String {
        format!("{}/svc/{}/**", self.root, role.as_str())
    }

    /// `{root}/alive/device/*` — every device's liveliness token.
    pub fn all_device_alive(&self) -> String {
        format!("{}/alive/device/*", self.root)
    }

    /// Parses `{root}/alive/{role}/{instance}` back into its parts.
    pub fn parse_alive(&self, key: &str) -> Option<(Role, InstanceId)> {
        let rest = key.strip_prefix(&self.root)?.strip_prefix("/alive/")?;
        let (role, instance) = rest.split_once('/')?;
        Some((role.parse().ok()?, InstanceId::new(instance).ok()?))
    }

    /// Parses `{root}/device/{serial}/frame/{frame_id}` back into its parts.
    pub fn parse_frame(&self, key: &str) -> Option<(DeviceSerial, FrameId)> {
        let rest = key.strip_prefix(&self.root)?.strip_prefix("/device/")?;
        let (serial, frame) = rest.split_once("/frame/")?;
        Some((
            DeviceSerial::from_key_chunk(serial).ok()?,
            FrameId::new(frame).ok()?,
        ))
    }

    /// Parses `{root}/alive/device/{serial}` back into the serial.
    pub fn parse_device_alive(&self, key: &str) -> Option<DeviceSerial> {
        let chunk = key
            .strip_prefix(&self.root)?
            .strip_prefix("/alive/device/")?;
        DeviceSerial::from_key_chunk(chunk).ok()
    }
}

/// The key expressions of every task's published records, by kind ([`Keys::recorded`]).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RecordedKeys {
    pub events: String,
    pub steps: String,
    pub outcomes: String,
    pub reflections: String,
    pub progress: String,
    pub calls: String,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_match_the_design_table() {
        let k = Keys::default();
        let task = TaskId::new("t1").unwrap();
        let dev = DeviceSerial::new("127.0.0.1:5555").unwrap();
        let frame = FrameId::new("f9").unwrap();
        assert_eq!(k.task_event(&task), "mobileuse/task/t1/event");
        assert_eq!(k.step(&task, 3), "mobileuse/task/t1/step/3");
        assert_eq!(
            k.reflection(&task, 3, ReflectionLevel::Trajectory),
            "mobileuse/task/t1/step/3/reflection/trajectory"
        );
        assert_eq!(k.progress(&task, 3), "mobileuse/task/t1/step/3/progress");
        assert_eq!(k.step_outcome(&task, 3), "mobileuse/task/t1/step/3/outcome");
        assert_eq!(k.model_call(&task, 12), "mobileuse/task/t1/call/12");
        assert_eq!(k.recorded().calls, "mobileuse/task/*/call/*");
        assert_eq!(k.device_info(&dev), "mobileuse/device/127.0.0.1:5555/info");
        assert_eq!(
            k.frame(&dev, &frame),
            "mobileuse/device/127.0.0.1:5555/frame/f9"
        );
        assert_eq!(k.act(&dev), "mobileuse/device/127.0.0.1:5555/act");
        let inst = InstanceId::new("ar-1").unwrap();
        assert_eq!(
            k.service(Role::ActionReflector, &inst),
            "mobileuse/svc/action-reflector/ar-1"
        );
        assert_eq!(
            k.alive(Role::ActionReflector, &inst),
            "mobileuse/alive/action-reflector/ar-1"
        );
    }

    #[test]
    fn alive_keys_parse_back() {
        let k = Keys::new("lab/phones").unwrap();
        let inst = InstanceId::new("p-2").unwrap();
        let key = k.alive(Role::Progressor, &inst);
        assert_eq!(k.parse_alive(&key), Some((Role::Progressor, inst)));
        assert_eq!(k.parse_alive("mobileuse/alive/progressor/p-2"), None);
        let dev = DeviceSerial::new("weird/serial").unwrap();
        assert_eq!(
            k.parse_device_alive(&k.device_alive(&dev)),
            Some(dev.clone())
        );
        let frame = FrameId::new("f1a-3").unwrap();
        assert_eq!(k.parse_frame(&k.frame(&dev, &frame)), Some((dev, frame)));
        assert_eq!(k.parse_frame("lab/phones/device/x/info"), None);
    }

    #[test]
    fn each_read_key_names_its_one_writer() {
        let k = Keys::new("lab").unwrap();
        let task = TaskId::new("t1").unwrap();
        let dev = DeviceSerial::new("emulator-5554").unwrap();
        let inst = InstanceId::new("op-1").unwrap();
        assert_eq!(k.operator_status(&inst), "lab/svc/operator/op-1/status");
        assert_eq!(k.operator_cancel(&inst), "lab/svc/operator/op-1/cancel");
        assert_eq!(k.all_operator_cancels(), "lab/svc/operator/*/cancel");
        assert_eq!(k.all_operator_statuses(), "lab/svc/operator/*/status");
        for (key, writer) in [
            (k.task_event(&task), Some(Role::Operator)),
            (k.all_task_events(), Some(Role::Operator)),
            (k.task_steps(&task), Some(Role::Operator)),
            (k.task_reflections(&task), Some(Role::Operator)),
            (k.task_progress(&task), Some(Role::Operator)),
            (k.task_outcomes(&task), Some(Role::Operator)),
            (k.task_calls(&task), Some(Role::Operator)),
            (k.device_info(&dev), Some(Role::DeviceBridge)),
            (k.all_device_info(), Some(Role::DeviceBridge)),
            (k.act(&dev), Some(Role::DeviceBridge)),
            (k.capture(&dev), Some(Role::DeviceBridge)),
            (k.frames(&dev), Some(Role::DeviceBridge)),
            (k.service(Role::Operator, &inst), Some(Role::Operator)),
            (k.operator_status(&inst), Some(Role::Operator)),
            (k.operator_cancel(&inst), Some(Role::Operator)),
            (
                k.service(Role::GlobalReflector, &inst),
                Some(Role::GlobalReflector),
            ),
            (k.knowledge_query(), Some(Role::Knowledge)),
            (k.everything(), None),
            (k.alive(Role::Operator, &inst), None),
            ("lab/svc/*/x".to_owned(), None),
            ("mobileuse/task/t1/event".to_owned(), None),
        ] {
            assert_eq!(k.writer(&key), writer, "{key}");
        }
    }

    #[test]
    fn roots_are_validated() {
        assert!(Keys::new("a/b").is_ok());
        for bad in ["", "a//b", "a/*", "a/$x", "/a"] {
            assert!(Keys::new(bad).is_err(), "{bad}");
        }
    }
}
