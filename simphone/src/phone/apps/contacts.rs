//! Contacts (`com.android.contacts`): the list (sorted by name, filtered by the search box,
//! scrolling), one contact's page and the new-contact form; and what touching them does.

use super::super::action::{Action, ContactsAction};
use super::super::state::{Contact, Field, PhoneState, Screen, ScrollKey};
use super::super::widgets::{List, Node, ScrollLimits, Widgets};
use crate::ui::{Align, Color, Paint, Rect};

/// The package.
pub const PACKAGE: &str = "com.android.contacts";

/// Avatar colour.
const AVATAR: Color = Color(3, 155, 229);

/// Indexes of the contacts the search query matches, sorted by name.
fn sorted_contacts(st: &PhoneState) -> Vec<usize> {
    let q = st.ui.contact_query.to_lowercase();
    let mut idx: Vec<usize> = (0..st.contacts.len())
        .filter(|i| {
            q.is_empty()
                || st.contacts[*i].name.to_lowercase().contains(&q)
                || st.contacts[*i].phone.contains(&q)
        })
        .collect();
    idx.sort_by(|a, b| {
        st.contacts[*a]
            .name
            .to_lowercase()
            .cmp(&st.contacts[*b].name.to_lowercase())
    });
    idx
}

/// The first letter of a name, for the avatar.
fn initial(name: &str) -> String {
    name.chars().next().map(String::from).unwrap_or_default()
}

/// The contact list with its search box.
pub fn list(w: &Widgets<'_>, limits: &mut ScrollLimits) -> Node {
    let w = w.with_package(PACKAGE);
    let (g, st) = (w.g, w.st);
    let mut root = w.page();
    let visible = sorted_contacts(st);
    let spec = List {
        key: ScrollKey::Contacts,
        top: g.r(0.0, 330.0, 0.0, 330.0).y1,
        row_h: 170.0,
        count: visible.len(),
        id: "contact_list",
    };
    let list = w.list(spec, limits, |i, rect| {
        let c = &st.contacts[visible[i]];
        let mut row = Node::new("android.view.ViewGroup", rect)
            .tap(Action::Contacts(ContactsAction::Open(visible[i])))
            .id(w.id("contact_row"));
        let circle = Rect::new(
            g.d(48.0),
            rect.y1 + g.d(25.0),
            g.d(168.0),
            rect.y1 + g.d(145.0),
        );
        row.push(w.badge(circle, AVATAR, &initial(&c.name), 56.0));
        let name_r = Rect::new(g.d(210.0), rect.y1, g.w - g.d(40.0), rect.y2);
        let name = Node::label(name_r, c.name.clone(), g.fs(46.0), Color::TEXT);
        row.push(name.id(w.id("cliv_name_textview")));
        row
    });
    root.push(list);
    root.push(w.app_bar("Contacts", false, None));
    let mut search_bg =
        Node::frame(g.r(0.0, 160.0, 1080.0, 330.0)).paint(Paint::Fill(Color::BACKGROUND));
    let r = g.r(40.0, 180.0, 1040.0, 310.0);
    search_bg.push(w.field(r, Field::ContactSearch, "Search contacts", "search_view"));
    root.push(search_bg);
    if visible.is_empty() {
        root.push(w.empty_message("No contacts"));
    }
    root.push(w.fab("Create contact", Action::Contacts(ContactsAction::New)));
    root
}

/// One contact: avatar, name and phone number.
pub fn detail(w: &Widgets<'_>, index: usize) -> Node {
    let w = w.with_package(PACKAGE);
    let g = w.g;
    let mut root = w.page();
    root.push(w.app_bar("Contact", true, None));
    if let Some(c) = w.st.contacts.get(index) {
        let circle = g.r(390.0, 220.0, 690.0, 520.0);
        root.push(w.badge(circle, AVATAR, &initial(&c.name), 140.0));
        let name_r = g.r(0.0, 560.0, 1080.0, 680.0);
        let name = w
            .text(name_r, &c.name, 64.0, Color::TEXT)
            .align(Align::Center);
        root.push(name.id(w.id("large_title")));
        let label_r = g.r(48.0, 760.0, 1040.0, 840.0);
        root.push(w.text(label_r, "Phone", 34.0, Color::TEXT_DIM));
        let phone_r = g.r(48.0, 830.0, 1040.0, 920.0);
        root.push(
            w.text(phone_r, &c.phone, 48.0, Color::TEXT)
                .id(w.id("header")),
        );
    }
    root
}

/// The new-contact form: name and phone.
pub fn editor(w: &Widgets<'_>) -> Node {
    let w = w.with_package(PACKAGE);
    let g = w.g;
    let mut root = w.page();
    let save_r = g.r(800.0, 30.0, 1040.0, 130.0);
    let save_action = Action::Contacts(ContactsAction::Save);
    let save = w.button(save_r, "Save", save_action, "editor_menu_save_button");
    root.push(w.app_bar("Create contact", true, Some(save)));
    let r = g.r(48.0, 220.0, 1032.0, 360.0);
    root.push(w.field(r, Field::ContactName, "Name", "name_field"));
    let r = g.r(48.0, 420.0, 1032.0, 560.0);
    root.push(w.field(r, Field::ContactPhone, "Phone", "phone_field"));
    root
}

/// What a touch in Contacts does.
pub fn apply(st: &mut PhoneState, action: ContactsAction) {
    let ui = &mut st.ui;
    match action {
        ContactsAction::Open(i) => ui.push(Screen::ContactDetail { index: i }),
        ContactsAction::New => {
            ui.contact_name.clear();
            ui.contact_phone.clear();
            ui.push(Screen::ContactEditor);
            ui.focus = Some(Field::ContactName);
        }
        ContactsAction::Save => {
            let name = ui.contact_name.trim().to_owned();
            let phone = ui.contact_phone.trim().to_owned();
            if !name.is_empty() || !phone.is_empty() {
                st.contacts.push(Contact { name, phone });
            }
            st.ui.pop();
        }
    }
}
