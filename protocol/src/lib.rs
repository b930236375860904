//! The MobileUse wire protocol: everything that crosses the bus.
//!
//! - [`ids`]: validated id newtypes that fit in one key chunk ([`TaskId`], [`DeviceSerial`], ...).
//! - [`role`]: the roles a process plays.
//! - [`messages`]: every message type of every role, and the [`Message`] trait.
//! - [`codec`]: the envelope and the only MessagePack code in the workspace.
//! - [`keys`]: one function per key expression.
//! - [`limits`]: the byte limit of every message kind (checked before decoding) and the
//!   field limits of requests.
//! - [`bus`]: the resolved bus settings, opening a Zenoh session, typed
//!   publish/subscribe/query/serve, liveliness and watches. No raw session leaves it.
//! - [`device`]: the typed device client ([`Device`]: info, capture, frame, act).
//! - [`pool`]: worker pools over liveliness, for services that scale out.
//! - [`apps`]: the one table of well-known apps (labels, packages, aliases, keywords).
//! - [`acl`]: who may do what on the bus, the table the router's access-control list is
//!   written from; [`secure`]: the Zenoh settings of the secure profile's identities and router.
//! - [`names`]: [`named_enum!`], enums whose variants each have one name.
//!
//! Flags, environment variables and configuration files are not read here but in
//! `mobileuse-runtime`: this crate is the wire format and the bus, nothing about processes.
//!
//! Architecture invariant: no other crate names the codec or formats a key expression.

pub mod acl;
pub mod apps;
pub mod bus;
pub mod codec;
pub mod device;
pub mod ids;
pub mod keys;
pub mod limits;
pub mod messages;
pub mod names;
pub mod pool;
pub mod role;
pub mod samples;
pub mod secure;

pub use bus::{
    AliveToken, Bus, BusConfig, BusError, BusEvent, Mode, QueryError, Service, Subscription, Watch,
};
pub use codec::{
    decode, decode_dynamic, encode, DecodeError, DynamicEnvelope, Envelope, Sender, WrongSender,
};
pub use device::{list_devices, Device, DeviceError, DeviceOp, DEVICE_QUERY_TIMEOUT};
pub use ids::{ActionId, DeviceSerial, FrameId, IdError, InstanceId, KnowledgeId, TaskId};
pub use keys::Keys;
pub use limits::LimitError;
pub use messages::*;
pub use pool::{PoolError, Served, WorkerPool};
pub use role::Role;
