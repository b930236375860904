//! One driver per phone: the lease a task or an exploration takes on a phone before it acts.
//!
//! A holder (a task id or an exploration run id, the first chunk of its action ids) takes the
//! phone on `device/{serial}/lease`; while it holds it, another holder's lease and actions
//! are refused with "busy: ... is driven by ...". The lease ends when its holder gives it
//! back, or when the process that took it is gone (its liveliness token, checked when
//! someone else wants the phone). The table belongs to the bridge, so a phone that
//! reconnects keeps its lease.

use std::collections::HashMap;
use std::sync::{Mutex, PoisonError};

use mobileuse_protocol::{ActionId, Bus, DeviceSerial, ErrorCode, Sender, ServiceError};
use tracing::info;

/// Who holds a phone.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Held {
    pub holder: String,
    pub by: Sender,
}

#[derive(Debug, Default)]
pub struct Leases {
    held: Mutex<HashMap<DeviceSerial, Held>>,
}

/// The holder an action belongs to: the first chunk of its id (`{task}.s{step}.{nonce}`,
/// `{run}.{label}.{nonce}`); a bare random id is its own holder.
pub fn holder_of(action_id: &ActionId) -> &str {
    let id = action_id.as_str();
    id.split_once('.').map_or(id, |(holder, _)| holder)
}

fn busy(serial: &DeviceSerial, held: &Held) -> ServiceError {
    ServiceError::new(
        ErrorCode::Unavailable,
        format!(
            "busy: {serial} is driven by {} ({}); wait for it to finish or use another phone \
             (`mobileuse devices` lists them)",
            held.holder, held.by
        ),
    )
}

impl Leases {
    fn current(&self, serial: &DeviceSerial) -> Option<Held> {
        self.held
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .get(serial)
            .cloned()
    }

    /// Whether the process that took `held` is still on the bus.
    async fn alive(bus: &Bus, held: &Held) -> bool {
        let key = bus.keys().alive(held.by.role, &held.by.instance);
        bus.alive_keys(&key)
            .await
            .map_or(true, |keys| !keys.is_empty())
    }

    /// The current holder unless it is gone (then the lease is dropped).
    async fn live_holder(&self, bus: &Bus, serial: &DeviceSerial) -> Option<Held> {
        let held = self.current(serial)?;
        if Self::alive(bus, &held).await {
            return Some(held);
        }
        info!(device = %serial, holder = %held.holder, by = %held.by, "the lease's holder is gone; the phone is free");
        let mut table = self.held.lock().unwrap_or_else(PoisonError::into_inner);
        if table.get(serial) == Some(&held) {
            table.remove(serial);
        }
        None
    }

    /// Takes `serial` for `holder`, or gives it back; refuses when another live holder has it.
    pub async fn request(
        &self,
        bus: &Bus,
        serial: &DeviceSerial,
        holder: &str,
        by: &Sender,
        release: bool,
    ) -> Result<Option<String>, ServiceError> {
        if release {
            let mut table = self.held.lock().unwrap_or_else(PoisonError::into_inner);
            if table.get(serial).is_some_and(|h| h.holder == holder) {
                table.remove(serial);
                info!(device = %serial, holder, "lease given back");
            }
            return Ok(table.get(serial).map(|h| h.holder.clone()));
        }
        match self.current(serial) {
            Some(held) if held.holder == holder => return Ok(Some(held.holder)),
            Some(_) => {
                if let Some(held) = self.live_holder(bus, serial).await {
                    return Err(busy(serial, &held));
                }
            }
            None => {}
        }
        let mut table = self.held.lock().unwrap_or_else(PoisonError::into_inner);
        if let Some(held) = table.get(serial).filter(|h| h.holder != holder) {
            return Err(busy(serial, held));
        }
        let held = Held {
            holder: holder.to_owned(),
            by: by.clone(),
        };
        info!(device = %serial, holder, by = %by, "lease taken");
        table.insert(serial.clone(), held);
        Ok(Some(holder.to_owned()))
    }

    /// Refuses an action of another holder while the phone is leased.
    pub async fn allows(
        &self,
        bus: &Bus,
        serial: &DeviceSerial,
        action_id: &ActionId,
    ) -> Result<(), ServiceError> {
        match self.current(serial) {
            Some(held) if held.holder != holder_of(action_id) => {
                match self.live_holder(bus, serial).await {
                    Some(held) => Err(busy(serial, &held)),
                    None => Ok(()),
                }
            }
            _ => Ok(()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::holder_of;
    use mobileuse_protocol::ActionId;

    #[test]
    fn an_action_belongs_to_the_first_chunk_of_its_id() {
        let id = ActionId::new("task-1.s4.0123abcd").unwrap();
        assert_eq!(holder_of(&id), "task-1");
        let bare = ActionId::new("a1b2c3").unwrap();
        assert_eq!(holder_of(&bare), "a1b2c3");
    }
}
